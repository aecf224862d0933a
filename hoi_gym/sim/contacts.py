"""Contact extraction between a hand's 16 contact links and one body."""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_gym.sim.scene import HandIndex


def link_of_geom(model: mujoco.MjModel, hand: HandIndex) -> np.ndarray:
    """(ngeom,) contact-link index 0-15 of each geom of the hand, -1 for every other geom."""
    lookup = np.full(model.ngeom, -1, dtype=np.int64)
    for i, body in enumerate(hand.link_bodies):
        lookup[model.geom_bodyid == body] = i
    return lookup


def hand_contacts(model: mujoco.MjModel, data: mujoco.MjData, hand: HandIndex, body_id: int,
                  geom_link: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Contacts of the hand's links with body ``body_id`` (not one of those links).

    Returns flags (16,) bool and force magnitudes (16,) [N] (norm of the contact force, summed over
    a link's contacts). ``geom_link``: cached :func:`link_of_geom` for speed.
    """
    lookup = link_of_geom(model, hand) if geom_link is None else geom_link
    flags, forces = np.zeros(16, dtype=bool), np.zeros(16)
    n = data.ncon
    if n == 0:
        return flags, forces
    geoms = data.contact.geom.ravel()  # contact i's two geoms at 2 i and 2 i + 1 (the ncon contacts)
    links = lookup[geoms]
    where = np.flatnonzero(links >= 0)  # the sides on a hand link, in contact order
    if len(where):  # ... whose other side (2 i + 1 - s) is on the body
        where = where[model.geom_bodyid[geoms[where ^ 1]] == body_id]
    if len(where) == 0:
        return flags, forces
    link = links[where]
    wrench = np.empty((len(where), 6))
    for row, i in zip(wrench, (where >> 1).tolist()):
        mujoco.mj_contactForce(model, data, i, row)
    flags[link] = True
    # bincount sums in contact order, as a loop of forces[link] += ‖f‖ would
    return flags, np.bincount(link, weights=np.sqrt(np.vecdot(wrench[:, :3], wrench[:, :3])), minlength=16)


def link_distances(model: mujoco.MjModel, data: mujoco.MjData, hand_geoms: np.ndarray, geom_link: np.ndarray,
                   other_geoms: np.ndarray, distmax: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of each contact link to a set of geoms (mj_geomDistance, capped at
    ``distmax``), and the unit direction from the nearest point on those geoms to the link geom's
    centre (world), for the current kinematics.

    hand_geoms: the hand's collision geom ids; geom_link: :func:`link_of_geom`. Returns (16,), (16, 3).
    """
    dist = np.full(16, float(distmax))
    normal = np.zeros((16, 3))
    fromto = np.zeros(6)
    for g in hand_geoms:
        link = geom_link[g]
        for o in other_geoms:
            value = mujoco.mj_geomDistance(model, data, int(g), int(o), distmax, fromto)
            if value < dist[link]:
                dist[link] = value
                out = data.geom_xpos[g] - fromto[3:]
                normal[link] = out / max(np.linalg.norm(out), 1e-12)
    return dist, normal
