"""Contact extraction between a hand's 16 contact links and one body, and between two hands."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from hoi_gym.hand import N_CONTACT_LINKS
from hoi_gym.sim.parts import HandIndex


def link_of_geom(model: mujoco.MjModel, hand: HandIndex) -> np.ndarray:
    """(ngeom,) contact-link index 0-15 of each geom of the hand, -1 for every other geom."""
    lookup = np.full(model.ngeom, -1, dtype=np.int64)
    for i, body in enumerate(hand.link_bodies):
        lookup[model.geom_bodyid == body] = i
    return lookup


def contact_pair_links(model: mujoco.MjModel, hand: HandIndex, body_id: int | np.ndarray,
                       geom_link: np.ndarray | None = None) -> np.ndarray:
    """(ngeom, ngeom) contact-link index 0-15 of a contact between geoms (g1, g2), either order,
    when one is on a hand link and the other on body ``body_id`` (an id, or an array of ids: any of
    those bodies; not one of those links); -1 for every other pair. ``geom_link``: cached
    :func:`link_of_geom`."""
    lookup = link_of_geom(model, hand) if geom_link is None else geom_link
    on_hand, on_body = lookup >= 0, np.isin(model.geom_bodyid, body_id)
    table = np.full((model.ngeom, model.ngeom), -1, dtype=np.int64)
    table[np.ix_(on_hand, on_body)] = lookup[on_hand, None]
    table[np.ix_(on_body, on_hand)] = lookup[None, on_hand]
    return table


def hands_pair_links(model: mujoco.MjModel, hands: Sequence[HandIndex],
                     body_ids: Sequence[int | np.ndarray]) -> np.ndarray:
    """(ngeom, ngeom) the :func:`contact_pair_links` of several hands in one table, hand i's on
    ``body_ids[i]`` (an id or ids), its links as 16 i + link (no two hands share a geom, so their
    tables do not overlap); -1 for every other pair."""
    table = np.full((model.ngeom, model.ngeom), -1, dtype=np.int64)
    for i, (hand, body) in enumerate(zip(hands, body_ids)):
        links = contact_pair_links(model, hand, body)
        on = links >= 0
        table[on] = links[on] + N_CONTACT_LINKS * i
    return table


def pair_link_map(pair_links: np.ndarray) -> dict[tuple[int, int], int]:
    """The pairs of a :func:`contact_pair_links` (or :func:`hands_pair_links`) table that map to a
    link, as {(g1, g2): link}: for :func:`link_contacts`' lookup per contact in Python, cheaper than
    indexing the table for the few contacts of a step."""
    first, second = (pair_links >= 0).nonzero()
    return dict(zip(zip(first.tolist(), second.tolist()), pair_links[first, second].tolist()))


def hand_contacts(model: mujoco.MjModel, data: mujoco.MjData, hand: HandIndex, body_id: int,
                  pair_links: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Contacts of the hand's links with body ``body_id`` (not one of those links).

    Returns flags (16,) bool and force magnitudes (16,) [N] (norm of the contact force, summed over
    a link's contacts). ``pair_links``: cached :func:`contact_pair_links` of (hand, body_id), for
    callers in a loop (building it costs an (ngeom, ngeom) table).
    """
    if pair_links is None:
        pair_links = contact_pair_links(model, hand, body_id)
    links, forces = link_contacts(model, data, pair_links)
    flags = np.zeros(N_CONTACT_LINKS, dtype=bool)
    flags[links] = True
    return flags, forces


_NO_LINKS = np.zeros(0, dtype=np.int64)
_NO_LINKS.setflags(write=False)


def link_contacts(model: mujoco.MjModel, data: mujoco.MjData, pair_links: np.ndarray | dict[tuple[int, int], int],
                  n_links: int = N_CONTACT_LINKS) -> tuple[np.ndarray, np.ndarray]:
    """The contact link of each of the current contacts that :func:`contact_pair_links`
    (``pair_links``: the table, or its :func:`pair_link_map`) maps to one, in contact order (k,),
    and the force magnitudes per link (``n_links``,) [N] (several hands' tables in one, hand i's
    links as 16 i + link: 16 per hand): :func:`contact_links`, then :func:`link_forces`."""
    contacts, links = contact_links(data, pair_links)
    if not contacts:
        return _NO_LINKS, np.zeros(n_links)
    return links, link_forces(model, data, contacts, links, n_links)


def contact_links(data: mujoco.MjData,
                  pair_links: np.ndarray | dict[tuple[int, int], int]) -> tuple[list[int], np.ndarray]:
    """The current contacts that ``pair_links`` (as :func:`link_contacts`) maps to a link: their
    ids in contact order (k ints) and their links (k,)."""
    if isinstance(pair_links, dict):  # a lookup per contact
        found = [(i, pair_links[a, b]) for i, (a, b) in enumerate(data.contact.geom.tolist()) if (a, b) in pair_links]
        if not found:
            return [], _NO_LINKS
        contacts, links = zip(*found)
        return list(contacts), np.array(links)
    if data.ncon == 0:
        return [], _NO_LINKS
    geom = data.contact.geom  # (ncon, 2)
    links = pair_links[geom[:, 0], geom[:, 1]]
    where = (links >= 0).nonzero()[0]  # np.flatnonzero less its wrapper
    return where.tolist(), links[where]


def link_forces(model: mujoco.MjModel, data: mujoco.MjData, contacts: list[int], links: np.ndarray,
                n_links: int = N_CONTACT_LINKS) -> np.ndarray:
    """(``n_links``,) [N] the force magnitudes of the ``contacts`` (ids, k >= 1) summed per link
    (``links`` (k,): :func:`contact_links`)."""
    wrench = np.empty((len(contacts), 6))
    for row, i in zip(wrench, contacts):
        mujoco.mj_contactForce(model, data, i, row)
    # bincount sums in contact order, as a loop of forces[link] += ‖f‖ would
    return np.bincount(links, weights=np.sqrt(np.vecdot(wrench[:, :3], wrench[:, :3])), minlength=n_links)


def hands_penetration(model: mujoco.MjModel, data: mujoco.MjData, a: HandIndex, b: HandIndex) -> float:
    """The deepest penetration [m, >= 0] among the current contacts between hand ``a`` and hand
    ``b`` (each hand: the bodies of its tree); 0 if they do not touch."""
    on_a = model.body_rootid == model.body_rootid[a.palm_body]
    on_b = model.body_rootid == model.body_rootid[b.palm_body]
    if data.ncon == 0:
        return 0.0
    bodies = model.geom_bodyid[data.contact.geom]  # (ncon, 2)
    between = (on_a[bodies[:, 0]] & on_b[bodies[:, 1]]) | (on_b[bodies[:, 0]] & on_a[bodies[:, 1]])
    return float(max(0.0, -data.contact.dist[between].min())) if between.any() else 0.0


def link_distances(model: mujoco.MjModel, data: mujoco.MjData, hand_geoms: np.ndarray, geom_link: np.ndarray,
                   other_geoms: np.ndarray, distmax: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of each contact link to a set of geoms (mj_geomDistance, capped at
    ``distmax``), and the unit direction from the nearest point on those geoms to the link geom's
    centre (world), for the current kinematics.

    hand_geoms: the hand's collision geom ids; geom_link: :func:`link_of_geom`. Returns (16,), (16, 3).
    """
    dist = np.full(N_CONTACT_LINKS, float(distmax))
    normal = np.zeros((N_CONTACT_LINKS, 3))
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
