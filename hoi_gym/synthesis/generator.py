"""SynH2R-style grasp reference generator for any object, conditioned on an approach direction.

For each reference: orient the palm to face the object along the approach direction (palm normal =
-approach, a roll about it that prefers the object's narrow side), aim at a point near the object's
centre, slide the open hand (thumb flat alongside the index finger) in until its first geom
is ``gap`` from the object (or the table), and let the wrist creep in, the object fixed, with
compliant torque-capped fingers until the palm touches; back off to ``clearance``. Then, for each
thumb stand-off (:func:`synthesis_poses.thumb_standoff`: the thumb in front of the palm beside the
wrist, so that closing sweeps it forwards against what the fingers pull towards the wrist), the
fingers close exactly as in the hold test below, but on the free object without gravity and with
the object damped, so that it drifts instead of being flung and comes to rest where the hand's
forces on it balance (:func:`close_on_free_object`). A label closed on a fixed object is not in
balance, and the hold test's squeeze pushes the released object out of the hand. The settled hand
is carried with the object back to its canonical pose (:func:`relabel`) and measured there.

Candidates are kept only if the thumb and at least ``min_fingers`` fingers in all touch the object,
the deepest penetration of the collision geometry is at most ``max_penetration_mm``, and the hand
stays clear of the table. The hold test then measures each: the object free, the table gone, the
wrist held, and the fingers keep closing towards :func:`synthesis_poses.closed` under
``hold_torque``, first for 0.3 s without gravity (the squeeze settles), then for ``hold_time`` with
it; ``quality["hold_slip_mm"]`` is how far the object has moved relative to the palm by then.
Selection: a candidate that slips at most ``hold_select`` is taken at once; otherwise the one that
slipped least of ``hold_candidates`` candidates is. Candidates that slip more than ``hold_slip``
are rejected outright (default inf). Each reference reports these figures in ``quality``.

Small objects: the closing thumb tip never comes within 4.5 cm of the curling fingertips, so power
grasps miss objects of a few centimetres (a 1 cm cube, a 2 cm marble, a 3.5 cm nut of
``hoi_gym.objects.unseen``: no candidate in 100 placements without the table). When the power
grasps fall short, each missing reference gets up to ``max_attempts`` precision-pinch placements
(``pinch``): the open pinch (:func:`synthesis_poses.pinch_open`) with
:data:`synthesis_poses.PINCH_POINT` on the aim point, closed towards :func:`synthesis_poses.pinch`
(thumb, index and middle tips meeting there), then the same checks and hold test; those
references record ``quality["pinch"] = 1``. Whatever still falls short is returned with a
:class:`ShortfallWarning` that counts why candidates were rejected.

Frames: the object rests in its canonical pose on the table, its origin (bottom centre) at
(0, 0, table_height). ``approach`` is a unit vector in the object frame pointing from the object
towards the hand.

Subjects: the search runs on a :class:`SynthesisScene`, one body fixed in its scene and a hold scene
(:class:`HoldScene`) where a :class:`Grip` says how that body moves and a :class:`CandidateTest`
how a candidate is tested; :func:`generate` builds a rigid object's, :mod:`hoi_gym.synthesis.articulated`
one part's of an articulated object (the other part is an obstacle the hand may not enter).
"""

from __future__ import annotations

import os
import time
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Protocol

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym import frames
from hoi_gym.grasps import synthesis_poses
from hoi_gym.grasps.pregrasp import PregraspConfig, sample_pregrasp
from hoi_gym.grasps.reference import GraspReference
from hoi_gym.hand import joint_limits, pose_from_qpos, qpos_from_pose
from hoi_gym.hand.builder import KD
from hoi_gym.hand.skeleton import MIRROR
from hoi_gym.objects import load_object
from hoi_gym.objects.asset import ObjectAsset
from hoi_gym.sim.contacts import contact_pair_links, hand_contacts, link_distances, link_of_geom
from hoi_gym.sim.control import critical_damping, set_pd_gains
from hoi_gym.sim.parts import TABLE_HEIGHT
from hoi_gym.sim.scene import Scene, hand_object_scene
from hoi_gym.sim.stepping import instabilities

TARGET_CONTACT_DISTANCE = 0.015  # SPEC §0.3: a link within 1.5 cm of the surface is a target contact
PALM_CENTRE = np.array([-0.055, -0.0135, -0.008])  # palm-surface centre, palm frame (right hand)


@dataclass(frozen=True)
class GeneratorConfig:
    """Tunables of the generator (SI units; angles in radians)."""

    gap: float = 0.004  # distance of the first hand geom to the surface after the slide-in [m]
    palm_advance: float = 0.06  # how far the wrist may creep in to reach palm contact [m]
    advance_speed: float = 0.15  # [m/s]
    # Finger dynamics: position control towards the target with a torque cap, so each joint flexes
    # until its link or one further out rests on the surface and then presses with at most the cap
    # (the reference kp 50 would drive the 3 g distal links centimetres into MuJoCo's soft contacts).
    finger_kp: float = 5.0
    finger_damping: float = 0.1
    finger_torque: float = 0.1  # torque cap while creeping in [N m]
    clearance: float = 0.001  # palm-to-object gap the hand backs off to before closing [m]
    thumb_oppositions: tuple[float, ...] = (0.6, 0.9, 1.2, 1.57)  # thumb stand-offs tried per placement [rad]
    close_time: float = 1.0  # closing on the free object, without gravity [s]
    close_damping: tuple[float, float] = (30.0, 0.1)  # object damping while closing [N s/m], [N m s/rad]
    control_substeps: int = 4
    wrist_kp: float = 3000.0  # stiff wrist translation
    aim_jitter: float = 0.25  # aim point spread, fraction of the object's extents
    max_finger_tilt: float = 0.5  # |z| of the finger direction (sine of its elevation)
    roll_width_scale: float = 0.03  # [m], see _sample_roll
    max_spread: float = 0.15  # finger fan-out of the pre-shape [rad]
    min_fingers: int = 3  # fingers (thumb included) that must touch
    max_penetration_mm: float = 5.0
    min_opposition: float = 0.3  # the thumb must push against another link from the other side
    max_attempts: int = 25  # placements per requested reference
    pinch: bool = True  # if the power grasps fall short, up to max_attempts pinch placements per missing reference
    hold_time: float = 1.0  # hold test (module docstring) [s]; 0 skips the test and the selection
    hold_torque: float = 0.3  # finger torque cap while holding, and closing [N m] (a policy's residual reaches 0.75)
    hold_select: float = 0.02  # a candidate that slips at most this is taken at once [m]
    hold_candidates: int = 6  # otherwise the least slipping of this many candidates is taken
    hold_slip: float = float("inf")  # largest accepted object displacement relative to the palm [m]
    hold_wrist_kp: float = 300.0  # wrist rotation gain while holding (translation: wrist_kp)
    table: bool = True
    table_height: float = TABLE_HEIGHT
    # articulation references (hoi_gym.synthesis.articulated): their test turns the hinge instead of the hold test
    turn: float = 0.3  # hinge turn the hand must follow [rad]
    turn_time: float = 1.0  # over this long [s]
    turn_slip: float = 0.25  # largest accepted slide of the palm over the top meanwhile, a fraction of its travel


class SynthesisScene:
    """The generator's scene of one subject and hand: ``scene`` (the hand, the subject fixed in its
    canonical pose, the table) with the index arrays the generator needs, and the hold test's scene
    ``hold`` (:class:`HoldScene`), where the hand closes.

    The subject is one body (``body``): a rigid object, or one part of an articulated object whose
    other part (``other_bodies``) the hand must keep out of. shape: that body's geometry in its own
    frame; pose: (pos (3,), quat (4,)) of its frame in the world (the references' object pose);
    name: the references' object_name; reference: their other fields (part, kind, angle; none for a
    rigid object); object_quat0 (4,): the object frame's orientation (an articulated object's base),
    in which approach directions are given; centre (3,): the aim point (world; default the centre of
    the body's bounding box). Candidates are placed and closed against ``object_geoms`` (the body's);
    ``solid_geoms`` (those and the other bodies') may not be entered."""

    def __init__(self, scene: Scene, side: str, cfg: GeneratorConfig, name: str, body: int, shape: ObjectAsset,
                 pose: tuple, hold: HoldScene, other_bodies: tuple[int, ...] = (), reference: dict | None = None,
                 object_quat0: np.ndarray | None = None, centre: np.ndarray | None = None):
        self.scene, self.name, self.body, self.hold = scene, name, body, hold
        self.reference = dict(reference or {})
        model = self.scene.model
        self.hand = self.scene.hands[side]
        self.object_pos, self.object_quat = np.array(pose[0]), np.array(pose[1])
        self.object_quat0 = self.object_quat if object_quat0 is None else np.asarray(object_quat0)
        self.geom_link = link_of_geom(model, self.hand)
        self.pair_links = contact_pair_links(model, self.hand, self.body, self.geom_link)
        collide = (model.geom_contype > 0) | (model.geom_conaffinity > 0)
        self.hand_geoms = np.flatnonzero((self.geom_link >= 0) & collide)
        self.object_geoms = np.flatnonzero((model.geom_bodyid == self.body) & collide)
        self.other_geoms = np.flatnonzero(np.isin(model.geom_bodyid, other_bodies) & collide)
        self.solid_geoms = np.concatenate([self.object_geoms, self.other_geoms])
        self.solid_pair_links = (self.pair_links if not other_bodies else
                                 contact_pair_links(model, self.hand, [body, *other_bodies], self.geom_link))
        self.table_geoms = [self.scene.table.geom] if cfg.table else []
        set_pd_gains(model, self.hand.actuators[:3], cfg.wrist_kp, critical_damping(model, self.hand, cfg.wrist_kp))
        fingers = self.hand.actuators[6:]
        set_pd_gains(model, fingers, cfg.finger_kp, 0.0)
        model.dof_damping[self.hand.dof[6:]] = cfg.finger_damping
        model.actuator_forcelimited[fingers] = 1
        model.actuator_forcerange[fingers] = (-cfg.finger_torque, cfg.finger_torque)
        model.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL  # 3x faster here; the label is a static pose
        if centre is None:
            centre = frames.to_world(shape.visual.bounds.mean(axis=0), self.object_pos, self.object_quat)
        self.centre = centre
        self.extents = shape.extents
        hull = shape.visual.convex_hull.vertices
        self.hull_points = frames.to_world(hull, self.object_pos, self.object_quat)
        self.top = float(self.hull_points[:, 2].max())  # the body's highest point (world z)

    def min_distance(self, geoms_b, distmax: float = 0.5) -> float:
        m, d = self.scene.model, self.scene.data
        return min((mujoco.mj_geomDistance(m, d, int(a), int(b), distmax, None)
                    for a in self.hand_geoms for b in geoms_b), default=distmax)

    def link_distances(self, distmax: float) -> tuple[np.ndarray, np.ndarray]:
        """(16,) link distances to the object and (16, 3) directions, see sim.link_distances."""
        return link_distances(self.scene.model, self.scene.data, self.hand_geoms, self.geom_link,
                              self.object_geoms, distmax)


class Grip(Protocol):
    """What the hand of a hold-type scene closes on: the grasped ``body`` (its frame is the
    references' object frame; slip is measured on it), the bodies whose contacts hold it
    (``contact_bodies``: an id or an array of ids), and how its state is set and read."""

    body: int
    contact_bodies: int | np.ndarray

    def place(self, data: mujoco.MjData, pos: np.ndarray, quat: np.ndarray) -> None:
        """Put the body's frame at ``pos`` (3,), ``quat`` (4,) (world) in freshly reset ``data``."""

    def pose(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The body's frame now: pos (3,), quat (4,), world (copies)."""

    def damping(self, close_damping: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """The dofs (k,) that move it and their damping (k,) while closing, from
        ``GeneratorConfig.close_damping`` (translation [N s/m], rotation [N m s/rad])."""


@dataclass(frozen=True)
class RigidGrip:
    """A rigid object on its free joint (qpos address ``free_qpos``, dof address ``free_dof``)."""

    body: int
    free_qpos: int
    free_dof: int

    @property
    def contact_bodies(self) -> int:
        return self.body

    def place(self, data: mujoco.MjData, pos: np.ndarray, quat: np.ndarray) -> None:
        data.qpos[self.free_qpos:self.free_qpos + 7] = np.concatenate((pos, quat))

    def pose(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        q = self.free_qpos
        return data.qpos[q:q + 3].copy(), data.qpos[q + 3:q + 7].copy()

    def damping(self, close_damping: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        return np.arange(self.free_dof, self.free_dof + 6), np.repeat(close_damping, 3)


class CandidateTest(Protocol):
    """How a hold-type scene tests a candidate: called as (hold, side, q (51,), object pose, cfg,
    pinch), returns the slip [m] (inf if the physics blew up), the links (16,) bool that carried
    force and more figures for ``quality``; a candidate whose test ``rejects`` it is counted under
    the REJECTIONS key ``rejection``."""

    rejection: str

    def rejects(self, slip: float, figures: dict, cfg: GeneratorConfig) -> bool: ...

    def __call__(self, hold: HoldScene, side: str, q: np.ndarray, object_pose: tuple, cfg: GeneratorConfig,
                 pinch: bool) -> tuple[float, np.ndarray, dict]: ...


class HoldTest:
    """The hold test (:func:`hold_test`) as a :class:`CandidateTest`: rejects slips above ``hold_slip``."""

    rejection = "hold"

    def rejects(self, slip: float, figures: dict, cfg: GeneratorConfig) -> bool:
        return slip > cfg.hold_slip

    def __call__(self, hold: HoldScene, side: str, q: np.ndarray, object_pose: tuple, cfg: GeneratorConfig,
                 pinch: bool) -> tuple[float, np.ndarray, dict]:
        return *hold_test(hold, side, q, object_pose, cfg.hold_time, pinch=pinch), {}


@dataclass
class HoldScene:
    """The hold test's scene (no table, no floor; gains of :func:`hold_gains`), what its hand
    closes on (``grip``) and how a candidate is tested there (``test``)."""

    scene: Scene
    grip: Grip
    test: CandidateTest = field(default_factory=HoldTest)


def hold_gains(scene: Scene, side: str, cfg: GeneratorConfig) -> None:
    """The hold test's gains on the ``side`` hand of ``scene``: the wrist stiff (translation
    ``wrist_kp``, rotation ``hold_wrist_kp``), the fingers closing as in synthesis (``finger_kp``,
    ``finger_damping``) but under ``hold_torque``."""
    model, hand = scene.model, scene.hands[side]
    set_pd_gains(model, hand.actuators[:3], cfg.wrist_kp, critical_damping(model, hand, cfg.wrist_kp))
    set_pd_gains(model, hand.actuators[3:6], cfg.hold_wrist_kp, KD)  # with the joint damping 1: about critical
    fingers = hand.actuators[6:]
    set_pd_gains(model, fingers, cfg.finger_kp, 0.0)
    model.dof_damping[hand.dof[6:]] = cfg.finger_damping
    model.actuator_forcelimited[fingers] = 1
    model.actuator_forcerange[fingers] = (-cfg.hold_torque, cfg.hold_torque)


def _hold_scene(asset: ObjectAsset, side: str, pose: tuple, cfg: GeneratorConfig) -> HoldScene:
    """The hold test's scene of a rigid object: the hand and the object, free, at ``pose``; contacts
    as in the environments (elliptic cones)."""
    scene = hand_object_scene(hands=(side,), objects=[asset], object_poses=[pose], table=False, floor=False)
    hold_gains(scene, side, cfg)
    body = scene.object_body_id(asset.name)
    return HoldScene(scene, RigidGrip(body, scene.parts[asset.name].free_qpos, int(scene.model.body_dofadr[body])))


def hold_test(hold: HoldScene, side: str, q: np.ndarray, object_pose: tuple, hold_time: float,
              settle: float = 0.3, pinch: bool = False) -> tuple[float, np.ndarray]:
    """The hold test (module docstring) of hand pose ``q`` (51,) on the hold scene's grasped body
    placed at ``object_pose`` (pos (3,), quat (4,)): the fingers first squeeze for ``settle`` seconds
    without gravity, then hold for ``hold_time`` seconds with it (heading for
    :func:`synthesis_poses.pinch` with ``pinch``, else :func:`synthesis_poses.closed`). Returns the
    body's displacement [m] in the palm frame since the start (inf if the physics blew up) and the
    links (16,) bool that carry force on the grip's contact bodies at the end (those of the settled
    squeeze if the object has left the hand)."""
    m, d = hold.scene.model, hold.scene.data
    body = squeeze(hold, side, q, object_pose, pinch)
    hand = hold.scene.hands[side]
    pairs = contact_pair_links(m, hand, hold.grip.contact_bodies)
    start = frames.to_local(d.xpos[body], d.xpos[hand.palm_body], d.xquat[hand.palm_body])
    unstable_before = instabilities(d)
    step_without_gravity(m, d, settle)  # let the fingers settle the squeeze first
    squeezed = hand_contacts(m, d, hand, body, pairs)[0]
    mujoco.mj_step(m, d, int(round(hold_time / m.opt.timestep)))
    if instabilities(d) > unstable_before:
        return float("inf"), squeezed
    held = hand_contacts(m, d, hand, body, pairs)[0]
    slip = np.linalg.norm(frames.to_local(d.xpos[body], d.xpos[hand.palm_body], d.xquat[hand.palm_body]) - start)
    return float(slip), held if held.any() else squeezed


def close_on_free_object(hold: HoldScene, side: str, q: np.ndarray, object_pose: tuple, cfg: GeneratorConfig,
                         pinch: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Close the fingers as the hold test does (``pinch`` as there), from hand pose ``q`` (51,) on the hold
    scene's grasped body, free (as its grip lets it move), at ``object_pose``, for ``close_time`` without
    gravity and with it damped (``close_damping``, :meth:`Grip.damping`), so that it comes to rest
    where the hand's forces on it balance (or out of reach). Returns the settled hand pose (51,) and
    the body's pos (3,), quat (4,) (world), None if the physics blew up."""
    m, d = hold.scene.model, hold.scene.data
    squeeze(hold, side, q, object_pose, pinch)
    dof, damping = hold.grip.damping(cfg.close_damping)
    saved = m.dof_damping[dof].copy()
    m.dof_damping[dof] = damping
    try:
        unstable_before = instabilities(d)
        step_without_gravity(m, d, cfg.close_time)
    finally:
        m.dof_damping[dof] = saved
    if instabilities(d) > unstable_before:
        return None
    return d.qpos[hold.scene.hands[side].qpos].copy(), *hold.grip.pose(m, d)


def squeeze(hold: HoldScene, side: str, q: np.ndarray, object_pose: tuple, pinch: bool = False) -> int:
    """Reset the hold scene to hand pose ``q`` (51,), the wrist held there, and its grasped body
    at ``object_pose`` (pos (3,), quat (4,), :meth:`Grip.place`), the fingers heading for
    :func:`synthesis_poses.closed` (:func:`synthesis_poses.pinch` with ``pinch``); returns the
    grasped body's id."""
    m, d = hold.scene.model, hold.scene.data
    mujoco.mj_resetData(m, d)
    hold.grip.place(d, *object_pose)
    hold.scene.set_hand_qpos(side, q)  # also holds the wrist at q
    d.ctrl[hold.scene.hands[side].actuators[6:]] = synthesis_poses.pinch() if pinch else synthesis_poses.closed()
    return hold.grip.body


def step_without_gravity(m: mujoco.MjModel, d: mujoco.MjData, seconds: float) -> None:
    """Step ``seconds`` of simulated time with gravity switched off."""
    gravity = m.opt.gravity.copy()
    m.opt.gravity[:] = 0.0
    try:
        mujoco.mj_step(m, d, int(round(seconds / m.opt.timestep)))
    finally:
        m.opt.gravity[:] = gravity


def relabel(q: np.ndarray, object_pos: np.ndarray, object_quat: np.ndarray, pos: np.ndarray,
            quat: np.ndarray) -> np.ndarray:
    """Hand pose ``q`` (51,) carried rigidly with the object from (object_pos (3,), object_quat (4,))
    to (pos, quat) (world), so the hand-object relative pose is unchanged; fingers unchanged."""
    wrist_pos, wrist_quat, fingers = pose_from_qpos(q)
    move = frames.rotation(quat) * frames.rotation(object_quat).inv()
    return qpos_from_pose(pos + move.apply(wrist_pos - object_pos), frames.quat_of(move * frames.rotation(wrist_quat)),
                          fingers)


_SCENES: dict[tuple, tuple[object, SynthesisScene]] = {}


def cached_scene(key: tuple, asset: object, build: Callable[[], SynthesisScene]) -> SynthesisScene:
    """The synthesis scene under ``key`` (hashable, e.g. (name, side, cfg)), built by ``build()`` once
    per ``asset`` (a new asset of the same name rebuilds it) and reused; a few recent ones kept."""
    cached = _SCENES.get(key)
    if cached is None or cached[0] is not asset:
        if len(_SCENES) >= 8:
            _SCENES.pop(next(iter(_SCENES)))
        cached = _SCENES[key] = (asset, build())
    return cached[1]


def _scene_for(asset: ObjectAsset, side: str, cfg: GeneratorConfig) -> SynthesisScene:
    """The synthesis scene of a rigid object: hand and object, fixed in its canonical pose (its
    origin at (0, 0, table_height)), on the table; cached (:func:`cached_scene`)."""

    def build() -> SynthesisScene:
        pose = ((0.0, 0.0, cfg.table_height), (1.0, 0.0, 0.0, 0.0))
        scene = hand_object_scene(hands=(side,), objects=[asset], object_poses=[pose], table=cfg.table,
                                  table_height=cfg.table_height, fixed_objects=True, floor=False)
        return SynthesisScene(scene, side, cfg, asset.name, scene.object_body_id(asset.name), asset, pose,
                              _hold_scene(asset, side, pose, cfg))

    return cached_scene((asset.name, side, cfg), asset, build)


def palm_rotation(approach: np.ndarray, roll: float) -> Rotation:
    """Wrist orientation whose palm (palm-frame -y) faces along -approach; ``roll`` [rad] turns
    the finger direction (palm -x) about the approach axis."""
    y = approach / np.linalg.norm(approach)
    ref = np.array([0.0, 0.0, 1.0]) if abs(y[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x0 = np.cross(y, ref)
    x0 /= np.linalg.norm(x0)
    x = Rotation.from_rotvec(roll * y).apply(x0)
    return Rotation.from_matrix(np.column_stack([x, y, np.cross(x, y)]))


def sample_approach(rng: np.random.Generator, min_z: float = -0.2) -> np.ndarray:
    """A random approach direction (3,) with z >= min_z (hands come from above or the sides)."""
    while True:
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        if v[2] >= min_z:
            return v


def _sample_roll(ss: SynthesisScene, a_world: np.ndarray, rng: np.random.Generator,
                 cfg: GeneratorConfig) -> Rotation | None:
    """Pick the palm roll about the approach axis: fingers (palm -x) roughly horizontal (neither
    into the table nor skywards), preferring rolls across which the object is narrow, as a hand
    wraps or pinches across an object's thin side (weight exp(-width / roll_width_scale))."""
    rolls = rng.uniform(0, 2 * np.pi) + np.linspace(0, 2 * np.pi, 24, endpoint=False)
    rots = [palm_rotation(a_world, r) for r in rolls]
    fingers = np.array([r.apply([1.0, 0.0, 0.0]) for r in rots])
    ok = np.abs(fingers[:, 2]) <= cfg.max_finger_tilt
    if not ok.any():
        return None
    width = np.ptp(ss.hull_points @ fingers.T, axis=0)
    weight = np.where(ok, np.exp(-width / cfg.roll_width_scale), 0.0)
    return rots[rng.choice(len(rots), p=weight / weight.sum())]


def _candidates(ss: SynthesisScene, side: str, approach: np.ndarray, rng: np.random.Generator,
                cfg: GeneratorConfig, rejected: Counter, pinch: bool = False) -> Iterator[tuple[np.ndarray, dict]]:
    """One placement and its closings, (qpos (51,), quality) per thumb stand-off (``pinch``: the
    one pinch closing, quality["pinch"] = 1); none if the placement failed. Counts what it
    discards in ``rejected`` (keys of REJECTIONS)."""
    a_world = frames.rotation(ss.object_quat0).apply(approach)
    failure = _place(ss, side, a_world, rng, cfg, pinch)
    if failure is not None:
        rejected[failure] += 1
    elif pinch:
        yield from _close_pinch(ss, side, cfg, rejected)
    else:
        yield from _close(ss, side, a_world, cfg, rejected)


def _place(ss: SynthesisScene, side: str, a_world: np.ndarray, rng: np.random.Generator,
           cfg: GeneratorConfig, pinch: bool = False) -> str | None:
    """Put the open hand (thumb flat) ``gap`` from the object along ``a_world`` (world unit
    vector, object -> hand), the palm centre aimed at it, clear of the table; with ``pinch``, the
    open pinch (:func:`synthesis_poses.pinch_open`) with PINCH_POINT on the aim point if it is
    clear there, else ``gap`` away. None if placed, else why not (a REJECTIONS key)."""
    rot = _sample_roll(ss, a_world, rng, cfg)
    if rot is None:
        return "roll"
    jitter = rng.uniform(-cfg.aim_jitter, cfg.aim_jitter, 3) * ss.extents
    jitter -= a_world * (jitter @ a_world)
    aim = ss.centre + jitter
    point = synthesis_poses.PINCH_POINT if pinch else PALM_CENTRE
    point = MIRROR @ point if side == "left" else point
    if pinch:
        fingers = synthesis_poses.pinch_open()
    else:
        fingers = synthesis_poses.preshape(rng.uniform(-cfg.max_spread, cfg.max_spread), thumb_flat=True)
    quat = frames.quat_of(rot)
    standoff = float(np.linalg.norm(ss.extents)) + 0.15

    def place(s: float) -> None:
        wrist = aim + a_world * s - rot.apply(point)
        ss.scene.set_hand_qpos(side, qpos_from_pose(wrist, quat, fingers))

    def table_clearance() -> float:
        return ss.min_distance(ss.table_geoms, 0.05) if ss.table_geoms else 1.0

    if pinch:  # the object between the open tips, if they clear it there
        place(0.0)
        if ss.min_distance(ss.solid_geoms, 0.05) >= cfg.gap and table_clearance() >= 0.0:
            return "over" if aim[2] > ss.top else None
    for _ in range(6):
        place(standoff)
        if table_clearance() < cfg.gap:  # the approach line runs through the table: aim higher
            aim[2] += cfg.gap - table_clearance() + 0.005
            continue
        far = standoff
        for _ in range(8):  # slide in until the object (any of its parts) is `gap` away
            dist = ss.min_distance(ss.solid_geoms, distmax=standoff + 1.0)
            if abs(dist - cfg.gap) < 5e-4:
                break
            standoff -= dist - cfg.gap
            place(standoff)
        if table_clearance() < 0.0:  # the table stops the hand first: back off until it is clear
            near = standoff
            for _ in range(10):
                standoff = 0.5 * (far + near)
                place(standoff)
                far, near = (far, standoff) if table_clearance() < 0.0 else (standoff, near)
            standoff = far
            place(standoff)
        break
    else:
        return "table_line"
    # not inside the object, not stopped by the table (or another part) short of it, not aiming over it
    if ss.min_distance(ss.solid_geoms, 0.05) < 0.0:
        return "inside"
    if ss.min_distance(ss.object_geoms, 0.05) > 0.02:
        return "short"
    return "over" if aim[2] > ss.top else None


def _close(ss: SynthesisScene, side: str, a_world: np.ndarray, cfg: GeneratorConfig,
           rejected: Counter) -> Iterator[tuple[np.ndarray, dict]]:
    """From the placement: creep in along -``a_world`` with compliant (torque-capped) open fingers
    until the palm touches the fixed object (at most ``palm_advance``), back off to ``clearance``;
    then per thumb stand-off that clears the object, close on the free object
    (:func:`close_on_free_object`), carry the settled hand with the object back to its canonical
    pose and measure it there (skipped if it crosses the table or the physics blew up: counted
    in ``rejected``)."""
    m, d = ss.scene.model, ss.scene.data
    idx = ss.hand
    unstable_before = instabilities(d)
    target = d.qpos[idx.qpos].copy()
    step = cfg.advance_speed * cfg.control_substeps * m.opt.timestep
    for _ in range(int(np.ceil(cfg.palm_advance / step))):
        if hand_contacts(m, d, idx, ss.body, ss.solid_pair_links)[0][0]:  # the palm touches the object
            break
        target[:3] -= a_world * step
        d.ctrl[idx.actuators] = target
        mujoco.mj_step(m, d, cfg.control_substeps)
    if instabilities(d) > unstable_before:
        rejected["unstable"] += 1
        return  # the physics blew up (MuJoCo reset the data): discard the placement
    q = d.qpos[idx.qpos].copy()
    ss.scene.set_hand_qpos(side, q)
    q[:3] += a_world * max(0.0, cfg.clearance - ss.min_distance(ss.solid_geoms, 0.05))
    for opposition in cfg.thumb_oppositions:
        q[6:] = synthesis_poses.thumb_standoff(q[6:], opposition)
        ss.scene.set_hand_qpos(side, q)
        if ss.min_distance(ss.solid_geoms, 0.05) < 0.0:
            rejected["thumb_blocked"] += 1
            continue
        if _settle(ss, side, q, cfg, rejected):
            yield _measure(ss, side)


def _close_pinch(ss: SynthesisScene, side: str, cfg: GeneratorConfig,
                 rejected: Counter) -> Iterator[tuple[np.ndarray, dict]]:
    """From the open pinch's placement: close towards :func:`synthesis_poses.pinch` on the free
    object, carry the settled hand back with it and measure it there (skipped, and counted in
    ``rejected``, if it crosses the table or the physics blew up)."""
    if _settle(ss, side, ss.scene.data.qpos[ss.hand.qpos].copy(), cfg, rejected, pinch=True):
        q, quality = _measure(ss, side)
        yield q, {**quality, "pinch": 1.0}


def _settle(ss: SynthesisScene, side: str, q: np.ndarray, cfg: GeneratorConfig, rejected: Counter,
            pinch: bool = False) -> bool:
    """Close from hand pose ``q`` (51,) on the free object (:func:`close_on_free_object`) and set
    the settled hand, carried back with the object, in the synthesis scene; False (counted in
    ``rejected``) if the physics blew up or the hand crosses the table."""
    pose = (ss.object_pos, ss.object_quat)
    settled = close_on_free_object(ss.hold, side, q, pose, cfg, pinch=pinch)
    if settled is None:
        rejected["unstable"] += 1
        return False
    ss.scene.set_hand_qpos(side, relabel(*settled, *pose))
    if ss.table_geoms and ss.min_distance(ss.table_geoms, 0.05) < 0.0:
        rejected["table_crossed"] += 1
        return False
    return True


def _measure(ss: SynthesisScene, side: str) -> tuple[np.ndarray, dict]:
    """The synthesis scene's hand pose, clipped into the joint limits (51,), and its quality."""
    m, d = ss.scene.model, ss.scene.data
    idx = ss.hand
    # MuJoCo's joint limits are soft: clip the recorded pose into them, then measure it
    d.qpos[idx.qpos] = np.clip(d.qpos[idx.qpos], *joint_limits(side).T)
    mujoco.mj_forward(m, d)
    q = d.qpos[idx.qpos].copy()
    dist, normal = ss.link_distances(0.05)
    touch = hand_contacts(m, d, idx, ss.body, ss.pair_links)[0]  # MuJoCo's own contacts at this pose
    per_finger = touch[1:].reshape(5, 3).any(axis=1)
    quality = {
        "n_contact_fingers": float(per_finger.sum()),
        "thumb_contact": float(per_finger[4]),
        "palm_contact": float(touch[0]),
        "n_contact_links": float(touch.sum()),
        "penetration_mm": 1000.0 * max(0.0, -min(dist.min(), ss.min_distance(ss.other_geoms, 0.05))),
        "opposition": opposition(normal, touch),
    }
    return q, quality


def opposition(normal: np.ndarray, touch: np.ndarray) -> float:
    """How squarely the thumb pushes against the rest of the hand: max over touching thumb links t
    and other touching links j of -n_t . n_j, from -1 (same side) to 1 (exactly opposite); -1 if
    the thumb or every other link is off the surface. normal (16, 3), touch (16,) bool."""
    thumb, rest = np.flatnonzero(touch[13:]) + 13, np.flatnonzero(touch[:13])
    if len(thumb) == 0 or len(rest) == 0:
        return -1.0
    return float(-(normal[thumb] @ normal[rest].T).min())


def generate(obj: ObjectAsset | str, side: str = "right", approach: np.ndarray | None = None, n: int = 1,
             seed: int = 0, config: GeneratorConfig | None = None) -> list[GraspReference]:
    """Synthesize ``n`` grasp references on ``obj`` (see the module docstring).

    obj: an ObjectAsset, or a name that :func:`hoi_gym.objects.load_object` loads ("ycb/025_mug",
    "procedural/0/3", a mesh path). approach: (3,) unit vector in the object frame from the object
    towards the hand; None samples one per reference. Bad arguments raise TypeError/ValueError
    before any work. If fewer than ``n`` candidates pass the quality checks within
    ``n * config.max_attempts`` placements, returns those that did (possibly none) and warns with a
    :class:`ShortfallWarning` that counts why the others were rejected.
    """
    if isinstance(obj, (str, os.PathLike)):
        obj = load_object(os.fspath(obj))
    if not isinstance(obj, ObjectAsset):
        raise TypeError(f"generate: obj must be an ObjectAsset or an object name, got {type(obj).__name__}")
    approach = check_request("generate", n, approach)
    cfg = config or GeneratorConfig()
    return synthesize(_scene_for(obj, side, cfg), side, approach, n, seed, cfg)


def check_request(caller: str, n, approach) -> np.ndarray | None:
    """The checks of a request for ``n`` references along ``approach`` (TypeError / ValueError
    naming ``caller``); returns the approach normalised (3,), or None."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"{caller}: n must be an integer, got {type(n).__name__} {n!r}")
    if n < 1:
        raise ValueError(f"{caller}: n must be >= 1, got {n}")
    if approach is None:
        return None
    approach = np.asarray(approach, dtype=np.float64)
    if approach.shape != (3,) or not np.all(np.isfinite(approach)) or np.linalg.norm(approach) < 1e-9:
        raise ValueError(f"{caller}: approach must be a finite non-zero (3,) vector, got {approach}")
    return approach / np.linalg.norm(approach)


def synthesize(ss: SynthesisScene, side: str, approach: np.ndarray | None, n: int, seed: int,
               cfg: GeneratorConfig) -> list[GraspReference]:
    """:func:`generate`'s work on a synthesis scene (any subject, :class:`SynthesisScene`), its
    arguments checked (:func:`check_request`): ``n`` references, each found by :func:`_search`, a
    :class:`ShortfallWarning` if fewer."""
    rng = np.random.default_rng(seed)
    starts = np.random.default_rng((seed, 1))  # start poses from their own stream: the grasps stay those of `seed`
    refs: list[GraspReference] = []
    rejected: Counter = Counter()
    for pinch in (False, True) if cfg.pinch else (False,):  # pinches only for what power grasps left short
        left = (n - len(refs)) * cfg.max_attempts
        while len(refs) < n and left > 0:
            start = time.perf_counter()
            found = _search(ss, side, approach, rng, cfg, left, rejected, pinch)
            if found is None:
                break
            q, quality, carrying, used = found
            left -= used
            quality["table"] = float(cfg.table)  # 0: synthesized without support, the hand may cross the table
            quality["time_s"] = time.perf_counter() - start  # this reference's search, rejected tries included
            refs.append(_reference(ss, side, ss.name, q, quality, starts, carrying))
    if len(refs) < n:
        subject = ss.name + (" {part} ({kind})".format(**ss.reference) if ss.reference else "")
        warnings.warn(shortfall(subject, side, cfg, n, len(refs), rejected), stacklevel=3)
    return refs


REJECTIONS = {  # why a placement or a candidate was discarded (ShortfallWarning's counts)
    "roll": "no palm roll keeps the fingers level",
    "table_line": "the approach runs into the table",
    "inside": "the open hand overlaps the object",
    "short": "the table stops the open hand short of the object",
    "over": "the aim point is above the object",
    "unstable": "the physics blew up",
    "thumb_blocked": "the thumb stand-off collides with the object",
    "table_crossed": "the closed hand crosses the table",
    "thumb": "the thumb does not touch",
    "fingers": "fewer than min_fingers fingers touch",
    "penetration": "penetration above max_penetration_mm",
    "opposition": "thumb opposition below min_opposition",
    "hold": "slipped more than hold_slip in the hold test",
    "turn": "slid over the top more than turn_slip of the palm's travel in the hinge-turn test",
}


class ShortfallWarning(UserWarning):
    """:func:`generate` delivered fewer references than asked (see :func:`shortfall`). Attributes:
    ``requested``, ``delivered``, ``placements`` (tried) and ``rejected`` (REJECTIONS key -> count)."""

    requested: int
    delivered: int
    placements: int
    rejected: dict[str, int]


def shortfall(name: str, side: str, cfg: GeneratorConfig, requested: int, delivered: int,
              counts: Counter) -> ShortfallWarning:
    """The warning of a short :func:`generate` call on object ``name``: its message says how many
    references it made, how many placements it tried and, most frequent first, why it rejected
    the rest (``counts``: REJECTIONS keys, plus ``placements`` and ``pinch_placements``)."""
    rejected = {key: counts[key] for key in REJECTIONS if counts[key]}
    limits = {"fingers": f"fewer than {cfg.min_fingers} fingers touch",
              "penetration": f"penetration above {cfg.max_penetration_mm:g} mm",
              "opposition": f"thumb opposition below {cfg.min_opposition:g}",
              "hold": f"slipped more than {1000 * cfg.hold_slip:g} mm in the hold test",
              "turn": f"slid over the top more than {cfg.turn_slip:g} of the palm's travel in the hinge-turn test"}
    reasons = ", ".join(f"{count} {limits.get(key, REJECTIONS[key])}"
                        for key, count in sorted(rejected.items(), key=lambda kv: -kv[1]))
    support = "on the table" if cfg.table else "without the table"
    tried = f"{counts['placements']} placements" + (f" + {counts['pinch_placements']} pinch placements"
                                                     if counts["pinch_placements"] else "")
    warning = ShortfallWarning(f"generate: {delivered} of {requested} references on {name!r} ({side} hand, {support}): "
                               f"{tried} tried ({cfg.max_attempts} per missing reference); "
                               f"rejected: {reasons or 'none'}")
    warning.requested, warning.delivered = requested, delivered
    warning.placements = counts["placements"] + counts["pinch_placements"]
    warning.rejected = rejected
    return warning


def _search(ss: SynthesisScene, side: str, approach: np.ndarray | None, rng: np.random.Generator,
            cfg: GeneratorConfig, placements: int, rejected: Counter,
            pinch: bool = False) -> tuple[np.ndarray, dict, np.ndarray | None, int] | None:
    """One reference's search: placements until a candidate passes the checks (at most
    ``placements``), then on until one slips at most ``hold_select`` or ``hold_candidates`` have
    passed (at most ``max_attempts`` placements more); the first that holds, else the least
    slipping. Returns its qpos (51,), quality, the links (16,) that carried force in its hold test
    (None without the test) and the placements it took to find the first candidate (the selection
    does not count against the caller's attempts); None if none passed. ``pinch``: pinch placements
    (:func:`_place`). Counts the placements (``rejected["placements"]``, or ``"pinch_placements"``)
    and each rejection (REJECTIONS keys) in ``rejected``."""
    pose = (ss.object_pos, ss.object_quat)
    best: tuple[float, np.ndarray, dict] | None = None
    tried = first = passed = 0  # placements tried, the one that gave the first candidate, candidates passed
    while tried < (placements if first == 0 else first + cfg.max_attempts):
        tried += 1
        rejected["pinch_placements" if pinch else "placements"] += 1
        direction = approach if approach is not None else sample_approach(rng)
        for q, quality in _candidates(ss, side, direction, rng, cfg, rejected, pinch):
            failure = _rejection(quality, cfg)
            if failure is not None:
                rejected[failure] += 1
                continue
            test = ss.hold.test
            slip, carrying, figures = (test(ss.hold, side, q, pose, cfg, pinch) if cfg.hold_time > 0
                                       else (0.0, None, {}))
            if slip == float("inf") or test.rejects(slip, figures, cfg):  # inf: the hold test blew up
                rejected[test.rejection if slip < float("inf") else "unstable"] += 1
                continue
            if cfg.hold_time > 0:
                quality["hold_slip_mm"] = 1000.0 * slip
                quality.update(figures)
            first, passed = first or tried, passed + 1
            if best is None or slip < best[0]:
                best = (slip, q, quality, carrying)
            if slip <= cfg.hold_select or passed >= cfg.hold_candidates:
                return *best[1:], first
    return None if best is None else (*best[1:], first)


def _rejection(quality: dict, cfg: GeneratorConfig) -> str | None:
    """The first contact check (module docstring) a candidate's ``quality`` fails (a REJECTIONS
    key), None if it passes them all."""
    if quality["thumb_contact"] < 1:
        return "thumb"
    if quality["n_contact_fingers"] < cfg.min_fingers:
        return "fingers"
    if quality["penetration_mm"] > cfg.max_penetration_mm:
        return "penetration"
    return "opposition" if quality["opposition"] < cfg.min_opposition else None


def start_pose(ss: SynthesisScene, side: str, q: np.ndarray, rng: np.random.Generator,
               config: PregraspConfig | None = None, clearance: float = 0.002, tries: int = 8) -> np.ndarray:
    """A pre-grasp start (51,) for the label ``q`` (51,) drawn by :func:`pregrasp.sample_pregrasp`,
    clear of the object by ``clearance`` [m] and of the table: each colliding draw is redrawn with
    the back-off scaled up by a quarter. Labels synthesized without the table (the hand may cross
    it) are checked against the object only."""
    supported = bool(ss.table_geoms)
    wrist_quat = frames.quat_from_euler_xyz(q[3:6])
    for k in range(tries):
        start = np.clip(sample_pregrasp(q, wrist_quat, rng, supported, config, scale=1.0 + 0.25 * k),
                        *joint_limits(side).T)
        ss.scene.set_hand_qpos(side, start)
        if ss.min_distance(ss.solid_geoms, 0.05) >= clearance and (
                not supported or ss.min_distance(ss.table_geoms, 0.05) >= 0.0):
            return start
    return start  # the last, farthest draw: the episode's first steps resolve what little overlaps


def complete_references(refs: list[GraspReference], seed: int = 0,
                        config: PregraspConfig | None = None) -> list[GraspReference]:
    """``refs`` with what the generator now records, where a reference lacks it: a pre-grasp start
    (:func:`start_pose`, drawn from ``seed`` and the reference's index) and force-derived target
    contacts (the links that carry force in the hold test, :func:`hold_test`; ``quality`` then has
    ``force_targets`` 1 and the test's ``hold_slip_mm``). Labels must be in the generator's frame
    (the object at rest in its canonical pose on the table at the default height) and on rigid
    objects (ValueError)."""
    out = []
    for i, ref in enumerate(refs):
        if ref.part is not None:
            raise ValueError(f"complete_references: reference {i} ({ref.object_name}) is on the {ref.part} of an "
                             "articulated object; generate_articulated records everything")
        canonical = (0.0, 0.0, TABLE_HEIGHT)
        if not (np.allclose(ref.object_pos, canonical) and np.allclose(np.abs(ref.object_quat[0]), 1.0)):
            raise ValueError(f"complete_references: reference {i} ({ref.object_name}) is not in the generator's "
                             f"frame (object at {canonical}, identity rotation)")
        cfg = GeneratorConfig(table=ref.quality.get("table", 1.0) > 0)
        ss = _scene_for(load_object(ref.object_name), ref.side, cfg)
        changes = {}
        if ref.start_qpos is None:
            changes["start_qpos"] = start_pose(ss, ref.side, ref.qpos, np.random.default_rng((seed, i)), config)
        if not ref.quality.get("force_targets"):
            slip, carrying = hold_test(ss.hold, ref.side, ref.qpos, (ref.object_pos, ref.object_quat), cfg.hold_time,
                                       pinch=ref.quality.get("pinch", 0.0) > 0)
            carrying[15] = True  # the reference code always sets the thumb distal target
            changes["target_contacts"] = carrying
            changes["quality"] = {**ref.quality, "force_targets": 1.0, "hold_slip_mm": 1000.0 * slip}
        out.append(ref.replace(**changes) if changes else ref)
    return out


def _reference(ss: SynthesisScene, side: str, name: str, q: np.ndarray, quality: dict, rng: np.random.Generator,
               carrying: np.ndarray | None) -> GraspReference:
    """Package the settled state as a label on object ``name``: keypoints in the grasped body's
    frame, a pre-grasp start pose (:func:`start_pose`), and as target contacts the links that
    carried force in the hold test (``carrying`` (16,); without the test, those within
    TARGET_CONTACT_DISTANCE of the surface); the subject's own fields (``ss.reference``: part, kind,
    angle)."""
    start = start_pose(ss, side, q, rng)
    ss.scene.set_hand_qpos(side, q)
    keypoints = frames.to_local(ss.scene.keypoints(side), ss.object_pos, ss.object_quat)
    if carrying is None:
        targets = ss.link_distances(TARGET_CONTACT_DISTANCE)[0] < TARGET_CONTACT_DISTANCE
    else:
        targets = carrying.copy()
        quality["force_targets"] = 1.0
    targets[15] = True  # the reference code always sets the thumb distal target
    return GraspReference.from_qpos(side, name, q, ss.object_pos, ss.object_quat, keypoints, targets,
                                    quality=quality, start_qpos=start, **ss.reference)
