"""Reading one hand's state in a scene, shared by the task cores of D-Grasp and ArtiGrasp.

:class:`HandReader` gives the :class:`~hoi_gym.tasks.dgrasp.DGraspState` of one hand of a scene
with one body as its object (D-Grasp: the rigid object; ArtiGrasp: the part the hand works on), the
contacts counted on that body or on several; :class:`HandsReader` the same of several hands at once
(ArtiGrasp's, :class:`~hoi_gym.tasks.artigrasp_hands.HandsState`); :func:`check_action` checks a
hand's action. All WORLD frame, as :mod:`hoi_gym.tasks.dgrasp`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from hoi_gym.hand import HAND_DOF, N_CONTACT_LINKS, N_FINGER_DOF, N_KEYPOINTS
from hoi_gym.sim import (ArticulatedIndex, Scene, contact_links, contact_pair_links, hands_pair_links, link_contacts,
                         link_forces, pair_link_map)
from hoi_gym.tasks import artigrasp_hands as hands_task
from hoi_gym.tasks import dgrasp as task

LINEAR_FIRST = np.array([3, 4, 5, 0, 1, 2])  # mj_objectVelocity's (angular, linear) -> (linear, angular)
# HandsReader's gather, field by field (HandsState's fields, in its order), each field's rows of all the hands
READ_LAYOUT = task.layout((
    ("qpos", HAND_DOF), ("wrist_vel", 6), ("finger_vel", N_FINGER_DOF), ("wrist_pos", 3), ("wrist_quat", 4),
    ("object_pos", 3), ("object_quat", 4), ("object_vel", 6), ("link_forces", N_CONTACT_LINKS),
    ("keypoints", 3 * N_KEYPOINTS), ("wrist_rot", 9), ("object_rot", 9)))
READ_SIZE = max(at.stop for at in READ_LAYOUT.values())  # a hand's values
_MATRICES = ("keypoints", "wrist_rot", "object_rot")  # (n, 21, 3) and (n, 3, 3) in HandsState
# the articulated object's values HandsReader reads with the hands': the base's pose (its rotation
# matrix too), its velocity (linear, angular), the hinge angle and its velocity
OBJECT_LAYOUT = task.layout((("base_pos", 3), ("base_quat", 4), ("base_rot", 9), ("base_vel", 6), ("hinge", 2)))


class DataViews(NamedTuple):
    """Views into one MjData's buffers, fetched once (each MjData attribute access makes a new
    array; the buffers live as long as the MjData)."""

    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    xpos: np.ndarray
    xquat: np.ndarray
    xmat: np.ndarray
    site_xpos: np.ndarray

    @classmethod
    def of(cls, data: mujoco.MjData) -> DataViews:
        return cls(data.qpos, data.qvel, data.ctrl, data.xpos, data.xquat, data.xmat, data.site_xpos)


def as_slice(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as the equal slice when its ids are consecutive (indexing with it makes a view,
    far cheaper than the array's copy), else ``index`` itself."""
    start = int(index[0]) if len(index) else 0
    stop = start + len(index)
    return slice(start, stop) if np.array_equal(index, np.arange(start, stop)) else index


def check_action(action, name: str = "action") -> np.ndarray:
    """``action`` as a float64 (51,) array; ValueError naming it (``name``) for another shape, NaN or inf."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (HAND_DOF,):
        raise ValueError(f"{name}: expected shape ({HAND_DOF},), got {a.shape}")
    if not task.all_finite(a):
        raise ValueError(f"{name}: contains NaN or inf")
    return a


class HandReader:
    """The state of hand ``side`` of ``scene`` with body ``body`` as its object; the link forces
    are the contacts with ``contact_bodies`` (an id or ids; default ``body``). Attributes: ``hand``
    (its index), ``views`` (:class:`DataViews`), ``joints``, ``finger_dof``, ``actuators`` (the
    hand's qpos, finger dof and actuator ids, as slices where consecutive)."""

    def __init__(self, scene: Scene, side: str, body: int, contact_bodies: int | np.ndarray | None = None):
        model = scene.model
        self.scene, self.hand, self.body = scene, scene.hands[side], body
        self.views = DataViews.of(scene.data)
        self._opt = model.opt
        self.joints, self.finger_dof, self.actuators = (
            as_slice(self.hand.qpos), as_slice(self.hand.dof[6:]), as_slice(self.hand.actuators))
        self._frame_bodies = np.array([self.hand.palm_body, body])  # palm, object
        self._velocity = np.empty((2, 6))  # mj_objectVelocity's output for the palm and the object
        self._velocity_rows = tuple(zip(self._velocity, self._frame_bodies.tolist()))
        self._pair_links = pair_link_map(
            contact_pair_links(model, self.hand, body if contact_bodies is None else contact_bodies))

    def state(self) -> task.DGraspState:
        """The current state; every array a fresh copy (``take``: numpy's cheaper path for rows),
        none checked."""
        m, d, v, bodies = self.scene.model, self.scene.data, self.views, self._frame_bodies
        for row, body in self._velocity_rows:  # world-oriented velocity at the body frame origin
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body, row, 0)
        vel = self._velocity.take(LINEAR_FIRST, axis=1)
        pos, quat = v.xpos.take(bodies, axis=0), v.xquat.take(bodies, axis=0)
        rot = v.xmat.take(bodies, axis=0).reshape(2, 3, 3)  # mju_quat2Mat of xquat
        _, forces = link_contacts(m, d, self._pair_links)
        return task.DGraspState.trusted(
            qpos=v.qpos[self.joints].copy(), wrist_vel=vel[0], finger_vel=v.qvel[self.finger_dof].copy(),
            wrist_pos=pos[0], wrist_quat=quat[0], object_pos=pos[1], object_quat=quat[1], object_vel=vel[1],
            wrist_rot=rot[0], object_rot=rot[1],
            # RaiSim reports contact impulses: force x sim step, so the cap lambda m_o keeps its scale
            link_forces=forces * self._opt.timestep,
            keypoints=v.site_xpos.take(self.hand.keypoint_sites, axis=0),
        )


class HandsReader:
    """The state of several hands of ``scene`` as one :class:`~hoi_gym.tasks.artigrasp_hands.HandsState`
    (n, ...): hand ``sides[i]`` with body ``bodies[i]`` as its object, its link forces the contacts
    with ``contact_bodies[i]`` (an id or ids); with ``articulated`` (an articulated object's index)
    that object's :data:`OBJECT_LAYOUT` values in the same read. Attributes: ``hands`` (their
    indices), ``views``, ``joints``, ``actuators`` ((n, 51) qpos and actuator ids).

    Every read goes into the reader's own buffers (no per-read allocation, the state's field views
    made once): a state read is overwritten by the next :meth:`state`."""

    def __init__(self, scene: Scene, sides: Sequence[str], bodies: Sequence[int],
                 contact_bodies: Sequence[int | np.ndarray], articulated: ArticulatedIndex | None = None):
        model, n = scene.model, len(sides)
        self.scene, self.hands = scene, [scene.hands[side] for side in sides]
        self.views = DataViews.of(scene.data)
        self._timestep = model.opt.timestep
        self.joints = np.array([hand.qpos for hand in self.hands])
        self.actuators = np.array([hand.actuators for hand in self.hands])
        frame_bodies = [(hand.palm_body, body) for hand, body in zip(self.hands, bodies)]
        extra = [] if articulated is None else [articulated.base]
        # mj_objectVelocity's bodies: each palm and object, the base, each once (a hand's object may be the base)
        velocity_bodies = list(dict.fromkeys(np.ravel(frame_bodies).tolist() + extra))
        self._pair_links = pair_link_map(hands_pair_links(model, self.hands, contact_bodies))
        self._n_links = N_CONTACT_LINKS * n
        # every value read is one gather from the data's arrays and the step's velocities and impulses, laid end to
        # end in one buffer (the data's copied in, mj_objectVelocity and the impulses written in place)
        sizes = {"qpos": model.nq, "qvel": model.nv, "xpos": 3 * model.nbody, "xquat": 4 * model.nbody,
                 "xmat": 9 * model.nbody, "site_xpos": 3 * model.nsite, "velocity": 6 * len(velocity_bodies),
                 "impulse": self._n_links}
        at = dict(zip(sizes, np.cumsum([0, *sizes.values()]).tolist()))
        self._sources = np.zeros(at["impulse"] + self._n_links)
        self._data_part = self._sources[:at["velocity"]]
        velocity = self._sources[at["velocity"]:at["impulse"]].reshape(-1, 6)
        self._velocity_rows = tuple(zip(velocity, velocity_bodies))
        velocity_at = {body: at["velocity"] + 6 * row + LINEAR_FIRST for row, body in enumerate(velocity_bodies)}
        self._impulses, self._touching = self._sources[at["impulse"]:], False  # 0 until a contact
        fields = []  # per hand: each field's indices into the concatenated arrays
        for i, (hand, (palm, body)) in enumerate(zip(self.hands, frame_bodies)):
            pos, quat, rot = (at[name] + size * np.array([palm, body])[:, None] + np.arange(size)
                              for name, size in (("xpos", 3), ("xquat", 4), ("xmat", 9)))
            fields.append(dict(
                qpos=at["qpos"] + hand.qpos, wrist_vel=velocity_at[palm], finger_vel=at["qvel"] + hand.dof[6:],
                wrist_pos=pos[0], wrist_quat=quat[0], object_pos=pos[1], object_quat=quat[1],
                object_vel=velocity_at[body],
                link_forces=at["impulse"] + N_CONTACT_LINKS * i + np.arange(N_CONTACT_LINKS),
                keypoints=at["site_xpos"] + 3 * hand.keypoint_sites[:, None] + np.arange(3), wrist_rot=rot[0],
                object_rot=rot[1]))
        gather = [hand[name] for name in READ_LAYOUT for hand in fields]
        if articulated is not None:
            base = articulated.base
            gather += [at["xpos"] + 3 * base + np.arange(3), at["xquat"] + 4 * base + np.arange(4),
                       at["xmat"] + 9 * base + np.arange(9), velocity_at[base],
                       [at["qpos"] + articulated.hinge_qpos, at["qvel"] + articulated.hinge_dof]]
        self._gather = np.concatenate(gather, axis=None)
        if not 0 <= self._gather.min() <= self._gather.max() < len(self._sources):  # read() gathers with mode="clip"
            raise ValueError(f"HandsReader: gather indices outside the {len(self._sources)} sources")
        self._values = values = np.empty(len(self._gather))
        self._data = (self.views.qpos, self.views.qvel, self.views.xpos, self.views.xquat, self.views.xmat,
                      self.views.site_xpos)
        self._hands = hands_task.HandsState(*[  # HandsState's fields, in its order, each a view of ``values``
            values[n * at.start:n * at.stop].reshape((n, -1, 3) if name in _MATRICES else (n, -1))
            for name, at in READ_LAYOUT.items()])
        self._object = None if articulated is None else values[n * READ_SIZE:]

    def state(self) -> tuple[hands_task.HandsState, np.ndarray | None]:
        """The current state, as :meth:`HandReader.state` for each hand (the same values): views
        of the reader's buffer (each field contiguous), none checked; and the articulated object's
        values (:data:`OBJECT_LAYOUT`, a view of the same buffer), None without one. The same
        objects every call, their values the current ones."""
        m, d = self.scene.model, self.scene.data
        for row, body in self._velocity_rows:  # world-oriented velocity at the body frame origin
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body, row, 0)
        contacts, links = contact_links(d, self._pair_links)
        if contacts:  # RaiSim reports contact impulses: force x sim step, so the cap lambda m_o keeps its scale
            np.multiply(link_forces(m, d, contacts, links, self._n_links), self._timestep, out=self._impulses)
        elif self._touching:  # else they are 0 already
            self._impulses.fill(0.0)
        self._touching = bool(contacts)
        np.concatenate(self._data, axis=None, out=self._data_part)
        self._sources.take(self._gather, out=self._values, mode="clip")  # "clip": no buffered copy (ids in range)
        return self._hands, self._object
