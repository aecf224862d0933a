"""SynH2R-style grasp reference generator for any object, conditioned on an approach direction.

For each reference: orient the palm to face the object along the approach direction (palm normal =
-approach, a roll about it that prefers the object's narrow side), aim at a point near the object's
centre, slide the open, thumb-opposed hand in until its first geom is ``gap`` from the object (or the
table), then act in simulation with the object fixed: the wrist creeps forward with compliant,
torque-capped fingers until the palm touches, stops, and the fingers head for a closed pose under
the torque cap, so every joint flexes until its link or one further out rests on the surface and
presses lightly (a compliant GraspIt-style auto-grasp). The settled state becomes the reference. Candidates are kept only if the thumb and at
least ``min_fingers`` fingers in all touch the object and the deepest penetration of the collision
geometry is at most ``max_penetration_mm``. A hold test then measures each candidate: the object
free, the table gone, the wrist held, and the fingers keep closing under ``hold_torque``, first for
0.3 s without gravity (the squeeze settles), then for ``hold_time`` with it;
``quality["hold_slip_mm"]`` is how far the object has moved relative to the palm by then.
Candidates that slip more than ``hold_slip`` are rejected; the default (inf) only records the
figure, because as of this strategy almost no candidate holds (the closing fingers curl into a
fist beside the object and push it out). Each reference reports these figures in ``quality``.

Frames: the object rests in its canonical pose on the table, its origin (bottom centre) at
(0, 0, table_height). ``approach`` is a unit vector in the object frame pointing from the object
towards the hand.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym import frames
from hoi_gym.grasps import synthesis_poses
from hoi_gym.grasps.reference import GraspReference
from hoi_gym.hand import joint_limits, qpos_from_pose
from hoi_gym.hand.builder import KD
from hoi_gym.hand.skeleton import MIRROR
from hoi_gym.objects.asset import ObjectAsset
from hoi_gym.sim.contacts import contact_pair_links, hand_contacts, link_distances, link_of_geom
from hoi_gym.sim.control import critical_damping, set_pd_gains
from hoi_gym.sim.scene import TABLE_HEIGHT, Scene, build_scene

_INSTABILITY = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)
TARGET_CONTACT_DISTANCE = 0.015  # SPEC §0.3: a link within 1.5 cm of the surface is a target contact
PALM_CENTRE = np.array([-0.055, -0.0135, -0.008])  # palm-surface centre, palm frame (right hand)


@dataclass(frozen=True)
class GeneratorConfig:
    """Tunables of the generator (SI units; angles in radians)."""

    gap: float = 0.004  # distance of the first hand geom to the surface after the slide-in [m]
    palm_advance: float = 0.06  # how far the wrist may creep in to reach palm contact [m]
    advance_speed: float = 0.15  # [m/s]
    # Closing dynamics: fingers head for the closed pose with a torque cap, so each joint flexes
    # until its link or one further out rests on the surface and then presses lightly (the
    # reference kp 50 would drive the 3 g distal links centimetres into MuJoCo's soft contacts).
    finger_kp: float = 5.0
    finger_damping: float = 0.1
    finger_torque: float = 0.1  # [N m]
    close_time: float = 1.25  # [s]
    control_substeps: int = 4
    wrist_kp: float = 3000.0  # stiff wrist translation while closing (the object is fixed)
    aim_jitter: float = 0.25  # aim point spread, fraction of the object's extents
    max_finger_tilt: float = 0.5  # |z| of the finger direction (sine of its elevation)
    roll_width_scale: float = 0.03  # [m], see _sample_roll
    max_spread: float = 0.15  # finger fan-out of the pre-shape [rad]
    min_fingers: int = 3  # fingers (thumb included) that must touch
    max_penetration_mm: float = 5.0
    min_opposition: float = 0.3  # the thumb must push against another link from the other side
    max_attempts: int = 25  # per requested reference
    hold_time: float = 1.0  # hold test (module docstring) [s]; 0 skips the test
    hold_torque: float = 0.3  # finger torque cap while holding [N m] (a policy's residual reaches 0.75)
    hold_slip: float = float("inf")  # largest accepted object displacement relative to the palm [m]
    hold_wrist_kp: float = 300.0  # wrist rotation gain while holding (translation: wrist_kp)
    table: bool = True
    table_height: float = TABLE_HEIGHT


class _SynthesisScene:
    """Hand + fixed object (+ table) with the index arrays the generator needs."""

    def __init__(self, asset: ObjectAsset, side: str, cfg: GeneratorConfig):
        pose = ((0.0, 0.0, cfg.table_height), (1.0, 0.0, 0.0, 0.0))
        self.scene: Scene = build_scene(hands=(side,), objects=[asset], object_poses=[pose],
                                        table=cfg.table, table_height=cfg.table_height,
                                        fixed_objects=True, floor=False)
        model = self.scene.model
        self.hand = self.scene.hands[side]
        self.body = self.scene.object_body_id(asset.name)
        self.object_pos, self.object_quat = np.array(pose[0]), np.array(pose[1])
        self.geom_link = link_of_geom(model, self.hand)
        self.pair_links = contact_pair_links(model, self.hand, self.body, self.geom_link)
        collide = (model.geom_contype > 0) | (model.geom_conaffinity > 0)
        self.hand_geoms = np.flatnonzero((self.geom_link >= 0) & collide)
        self.object_geoms = np.flatnonzero((model.geom_bodyid == self.body) & collide)
        self.table_geoms = [model.geom("table_col").id] if cfg.table else []
        set_pd_gains(model, self.hand.actuators[:3], cfg.wrist_kp, critical_damping(model, self.hand, cfg.wrist_kp))
        fingers = self.hand.actuators[6:]
        set_pd_gains(model, fingers, cfg.finger_kp, 0.0)
        model.dof_damping[self.hand.dof[6:]] = cfg.finger_damping
        model.actuator_forcelimited[fingers] = 1
        model.actuator_forcerange[fingers] = (-cfg.finger_torque, cfg.finger_torque)
        model.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL  # 3x faster here; the label is a static pose
        centre = asset.visual.bounds.mean(axis=0)
        self.centre = frames.to_world(centre, self.object_pos, self.object_quat)
        self.extents = asset.extents
        self.top = float(self.object_pos[2] + asset.height)
        hull = asset.visual.convex_hull.vertices
        self.hull_points = frames.to_world(hull, self.object_pos, self.object_quat)
        self.hold = _hold_scene(asset, side, pose, cfg) if cfg.hold_time > 0 else None

    def min_distance(self, geoms_b, distmax: float = 0.5) -> float:
        m, d = self.scene.model, self.scene.data
        return min((mujoco.mj_geomDistance(m, d, int(a), int(b), distmax, None)
                    for a in self.hand_geoms for b in geoms_b), default=distmax)

    def link_distances(self, distmax: float) -> tuple[np.ndarray, np.ndarray]:
        """(16,) link distances to the object and (16, 3) directions, see sim.link_distances."""
        return link_distances(self.scene.model, self.scene.data, self.hand_geoms, self.geom_link,
                              self.object_geoms, distmax)


def _hold_scene(asset: ObjectAsset, side: str, pose: tuple, cfg: GeneratorConfig) -> Scene:
    """The hold test's scene: the hand and the object, free, at ``pose``; no table, no floor. The
    wrist is stiff (translation ``wrist_kp``, rotation ``hold_wrist_kp``), the fingers close as in
    synthesis (``finger_kp``, ``finger_damping``) but under ``hold_torque``; contacts as in the
    environments (elliptic cones)."""
    scene = build_scene(hands=(side,), objects=[asset], object_poses=[pose], table=False, floor=False)
    model, hand = scene.model, scene.hands[side]
    set_pd_gains(model, hand.actuators[:3], cfg.wrist_kp, critical_damping(model, hand, cfg.wrist_kp))
    set_pd_gains(model, hand.actuators[3:6], cfg.hold_wrist_kp, KD)  # with the joint damping 1: about critical
    fingers = hand.actuators[6:]
    set_pd_gains(model, fingers, cfg.finger_kp, 0.0)
    model.dof_damping[hand.dof[6:]] = cfg.finger_damping
    model.actuator_forcelimited[fingers] = 1
    model.actuator_forcerange[fingers] = (-cfg.hold_torque, cfg.hold_torque)
    return scene


def hold_slip(scene: Scene, side: str, q: np.ndarray, object_pose: tuple, hold_time: float,
              settle: float = 0.3) -> float:
    """The hold test (module docstring) of hand pose ``q`` (51,) on the scene's one object placed
    at ``object_pose`` (pos (3,), quat (4,)): the fingers first squeeze for ``settle`` seconds without
    gravity, then hold for ``hold_time`` seconds with it; returns the object's displacement [m] in
    the palm frame since the start, inf if the physics blew up."""
    m, d = scene.model, scene.data
    body = next(iter(scene.objects.values()))
    palm = scene.hands[side].palm_body
    free = m.jnt_qposadr[m.body_jntadr[body]]
    mujoco.mj_resetData(m, d)
    d.qpos[free:free + 7] = np.concatenate(object_pose)
    scene.set_hand_qpos(side, q)  # also holds the wrist at q
    d.ctrl[scene.hands[side].actuators[6:]] = synthesis_poses.closed()
    start = frames.to_local(d.xpos[body], d.xpos[palm], d.xquat[palm])
    unstable_before = sum(d.warning[w].number for w in _INSTABILITY)
    gravity = m.opt.gravity.copy()
    m.opt.gravity[:] = 0.0  # let the fingers settle the squeeze first
    try:
        mujoco.mj_step(m, d, int(round(settle / m.opt.timestep)))
    finally:
        m.opt.gravity[:] = gravity
    mujoco.mj_step(m, d, int(round(hold_time / m.opt.timestep)))
    if sum(d.warning[w].number for w in _INSTABILITY) > unstable_before:
        return float("inf")
    return float(np.linalg.norm(frames.to_local(d.xpos[body], d.xpos[palm], d.xquat[palm]) - start))


_SCENES: dict[tuple[str, str, GeneratorConfig], tuple[ObjectAsset, _SynthesisScene]] = {}


def _scene_for(asset: ObjectAsset, side: str, cfg: GeneratorConfig) -> _SynthesisScene:
    """The synthesis scene of (asset, side, cfg), built once and reused (a few recent ones kept)."""
    key = (asset.name, side, cfg)
    cached = _SCENES.get(key)
    if cached is None or cached[0] is not asset:
        if len(_SCENES) >= 8:
            _SCENES.pop(next(iter(_SCENES)))
        cached = _SCENES[key] = (asset, _SynthesisScene(asset, side, cfg))
    return cached[1]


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


def _sample_roll(ss: _SynthesisScene, a_world: np.ndarray, rng: np.random.Generator,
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


def _attempt(ss: _SynthesisScene, side: str, approach: np.ndarray, rng: np.random.Generator,
             cfg: GeneratorConfig) -> tuple[np.ndarray, dict] | None:
    """One placement + closing; returns (qpos (51,), quality) or None if either fails."""
    a_world = frames.rotation(ss.object_quat).apply(approach)
    return _close(ss, side, a_world, cfg) if _place(ss, side, a_world, rng, cfg) else None


def _place(ss: _SynthesisScene, side: str, a_world: np.ndarray, rng: np.random.Generator,
           cfg: GeneratorConfig) -> bool:
    """Put the open, thumb-opposed hand ``gap`` from the object along ``a_world`` (world unit
    vector, object -> hand), clear of the table; False if no such placement was found."""
    rot = _sample_roll(ss, a_world, rng, cfg)
    if rot is None:
        return False
    jitter = rng.uniform(-cfg.aim_jitter, cfg.aim_jitter, 3) * ss.extents
    jitter -= a_world * (jitter @ a_world)
    aim = ss.centre + jitter
    palm_centre = MIRROR @ PALM_CENTRE if side == "left" else PALM_CENTRE
    fingers = synthesis_poses.preshape(rng.uniform(-cfg.max_spread, cfg.max_spread))
    quat = frames.quat_of(rot)
    standoff = float(np.linalg.norm(ss.extents)) + 0.15

    def place(s: float) -> None:
        wrist = aim + a_world * s - rot.apply(palm_centre)
        ss.scene.set_hand_qpos(side, qpos_from_pose(wrist, quat, fingers))

    def table_clearance() -> float:
        return ss.min_distance(ss.table_geoms, 0.05) if ss.table_geoms else 1.0

    for _ in range(6):
        place(standoff)
        if table_clearance() < cfg.gap:  # the approach line runs through the table: aim higher
            aim[2] += cfg.gap - table_clearance() + 0.005
            continue
        far = standoff
        for _ in range(8):  # slide in until the object is `gap` away
            dist = ss.min_distance(ss.object_geoms, distmax=standoff + 1.0)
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
        return False
    to_object = ss.min_distance(ss.object_geoms, 0.05)
    # not inside the object, not stopped by the table short of it, not aiming over it
    return 0.0 <= to_object <= 0.02 and aim[2] <= ss.top


def _close(ss: _SynthesisScene, side: str, a_world: np.ndarray,
           cfg: GeneratorConfig) -> tuple[np.ndarray, dict] | None:
    """From the placement: creep in until the palm touches, close the fingers under the torque
    cap, and measure the settled pose; None if the physics blew up."""
    m, d = ss.scene.model, ss.scene.data
    idx = ss.hand
    unstable_before = sum(d.warning[w].number for w in _INSTABILITY)
    target = d.qpos[idx.qpos].copy()
    ctrl_dt = cfg.control_substeps * m.opt.timestep
    # creep in with compliant (torque-capped) open fingers until the palm touches
    step = cfg.advance_speed * ctrl_dt
    for _ in range(int(np.ceil(cfg.palm_advance / step))):
        if hand_contacts(m, d, idx, ss.body, ss.pair_links)[0][0]:
            break
        target[:3] -= a_world * step
        d.ctrl[idx.actuators] = target
        mujoco.mj_step(m, d, cfg.control_substeps)
    # hold the wrist where it is (no preload into the object) and close the fingers
    target[:3] = d.qpos[idx.qpos[:3]]
    target[6:] = synthesis_poses.closed()
    d.ctrl[idx.actuators] = target
    mujoco.mj_step(m, d, int(cfg.close_time / m.opt.timestep))
    if sum(d.warning[w].number for w in _INSTABILITY) > unstable_before:
        return None  # the physics blew up (MuJoCo reset the data): discard the attempt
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
        "penetration_mm": 1000.0 * max(0.0, -dist.min()),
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


def generate(obj: ObjectAsset, side: str = "right", approach: np.ndarray | None = None, n: int = 1,
             seed: int = 0, config: GeneratorConfig | None = None) -> list[GraspReference]:
    """Synthesize ``n`` grasp references on ``obj`` (see the module docstring).

    approach: (3,) unit vector in the object frame from the object towards the hand; None samples
    one per reference. Raises RuntimeError if fewer than ``n`` candidates pass the quality checks
    within ``n * config.max_attempts`` attempts.
    """
    cfg = config or GeneratorConfig()
    if n < 1:
        raise ValueError(f"generate: n must be >= 1, got {n}")
    if approach is not None:
        approach = np.asarray(approach, dtype=np.float64)
        if approach.shape != (3,) or not np.all(np.isfinite(approach)) or np.linalg.norm(approach) < 1e-9:
            raise ValueError(f"generate: approach must be a finite non-zero (3,) vector, got {approach}")
        approach = approach / np.linalg.norm(approach)
    rng = np.random.default_rng(seed)
    ss = _scene_for(obj, side, cfg)
    refs: list[GraspReference] = []
    start = time.perf_counter()
    for _ in range(n * cfg.max_attempts):
        if len(refs) == n:
            break
        direction = approach if approach is not None else sample_approach(rng)
        result = _attempt(ss, side, direction, rng, cfg)
        if result is None:
            continue
        q, quality = result
        if (quality["thumb_contact"] < 1 or quality["n_contact_fingers"] < cfg.min_fingers
                or quality["penetration_mm"] > cfg.max_penetration_mm
                or quality["opposition"] < cfg.min_opposition):
            continue
        if ss.hold is not None:
            slip = hold_slip(ss.hold, side, q, (ss.object_pos, ss.object_quat), cfg.hold_time)
            quality["hold_slip_mm"] = 1000.0 * slip
            if slip > cfg.hold_slip:
                continue
        quality["table"] = float(cfg.table)  # 0: synthesized without support, the hand may cross the table
        quality["time_s"] = time.perf_counter() - start  # this reference's search, rejected tries included
        refs.append(_reference(ss, side, obj.name, q, quality))
        start = time.perf_counter()
    if len(refs) < n:
        raise RuntimeError(f"generate: only {len(refs)} of {n} grasps on {obj.name!r} passed the quality "
                           f"checks in {n * cfg.max_attempts} attempts")
    return refs


def _reference(ss: _SynthesisScene, side: str, name: str, q: np.ndarray, quality: dict) -> GraspReference:
    """Package the settled state as a label: keypoints in the object frame, target contacts."""
    ss.scene.set_hand_qpos(side, q)
    keypoints = frames.to_local(ss.scene.keypoints(side), ss.object_pos, ss.object_quat)
    targets = ss.link_distances(TARGET_CONTACT_DISTANCE)[0] < TARGET_CONTACT_DISTANCE
    targets[15] = True  # the reference code always sets the thumb distal target
    return GraspReference.from_qpos(side, name, q, ss.object_pos, ss.object_quat, keypoints, targets,
                                    quality=quality)
