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
    """Contacts of the hand's links with body ``body_id``.

    Returns flags (16,) bool and force magnitudes (16,) [N] (norm of the contact force, summed over
    a link's contacts). ``geom_link``: cached :func:`link_of_geom` for speed.
    """
    lookup = link_of_geom(model, hand) if geom_link is None else geom_link
    flags = np.zeros(16, dtype=bool)
    forces = np.zeros(16)
    n = data.ncon
    if n == 0:
        return flags, forces
    geoms = data.contact.geom[:n]
    bodies = model.geom_bodyid[geoms]
    links = lookup[geoms]
    hit1 = (links[:, 0] >= 0) & (bodies[:, 1] == body_id)
    hit2 = (links[:, 1] >= 0) & (bodies[:, 0] == body_id)
    wrench = np.zeros(6)
    for i in np.flatnonzero(hit1 | hit2):
        link = links[i, 0] if hit1[i] else links[i, 1]
        mujoco.mj_contactForce(model, data, int(i), wrench)
        flags[link] = True
        forces[link] += np.linalg.norm(wrench[:3])
    return flags, forces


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
