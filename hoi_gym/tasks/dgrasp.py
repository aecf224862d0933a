"""D-Grasp (SPEC §1) as pure numpy functions: the feature layer Φ(s, D), the reward terms, residual
PD actions with wrist guidance, and the motion-synthesis wrist target.

Frames: *world* is the simulation frame; the *wrist frame* is the palm body frame (``wrist_pos``,
``wrist_quat`` in the world); the *object frame* is the object body frame. Quaternions are (4,)
wxyz; metres, radians, seconds, kilograms. Keypoints follow ``hoi_gym.hand.keypoint_names()``
(wrist, 15 joints, then the 5 tips), contact links ``contact_link_names()`` (palm, then
proximal/middle/distal per finger). No simulation here: an env reads its simulation into a
:class:`DGraspState` and calls these functions (which use MuJoCo's ``mju_*`` quaternion math only).

Every step runs through this module, so the per-step math is lean: the public functions check their
arguments and call an unchecked twin (``*_unchecked``, or a leading underscore where only this
module calls it) with the same math, which the composites (:func:`goal_errors`, :func:`reward_terms`,
:func:`dgrasp_features`) and the env call on a state's and a goal's arrays, checked when those were
built. The twins save about 60 µs of an env step's ~300 µs of non-physics work (pd_targets 18 → 11 µs,
wrist guidance 5 → 1, reward terms 36 → 16, features 47 → 19, by timeit on a loaded 2-core machine). Constant operands are arrays, not Python
scalars (numpy converts a scalar operand on every call), and 3-vectors often go through plain floats.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import NamedTuple

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym import frames
from hoi_gym.checks import as_array
from hoi_gym.tasks import imitation
from hoi_gym.tasks.imitation import IMPULSE_CAP_PER_KG, wrap_angle
from hoi_gym.grasps import pregrasp
from hoi_gym.grasps.reference import GraspReference
from hoi_gym.hand import HAND_DOF, N_CONTACT_LINKS, N_FINGER_DOF, N_KEYPOINTS, THUMB_LINKS, open_pose

BETA_RATES = (0.001, 0.0005)  # motion-synthesis ramps per step: position, rotation


def _set_arrays(obj, shapes: dict[str, tuple[int, ...]], dtype=np.float64) -> None:
    for name, shape in shapes.items():
        value = as_array(f"{type(obj).__name__}.{name}", getattr(obj, name), shape, dtype, copy=True)
        object.__setattr__(obj, name, value)


@dataclass(frozen=True, eq=False)
class DGraspGoal:
    """The grasp reference D as Φ and the reward use it, all in the OBJECT frame.

    keypoints (21, 3): target keypoints. finger_pose (45,): target finger angles.
    wrist_pos (3,), wrist_quat (4, wxyz): target wrist pose. target_contacts (16,) bool.
    ``wrist_euler`` (3,): intrinsic XYZ Euler of wrist_quat, derived once. ArtiGrasp: the OBJECT
    frame is that of the part the hand works on.
    """

    keypoints: np.ndarray
    finger_pose: np.ndarray
    wrist_pos: np.ndarray
    wrist_quat: np.ndarray
    target_contacts: np.ndarray
    wrist_euler: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _set_arrays(self, {"keypoints": (N_KEYPOINTS, 3), "finger_pose": (N_FINGER_DOF,),
                           "wrist_pos": (3,), "wrist_quat": (4,)})
        _set_arrays(self, {"target_contacts": (N_CONTACT_LINKS,)}, dtype=bool)
        object.__setattr__(self, "wrist_euler", frames.euler_xyz_from_quat(self.wrist_quat))

    @classmethod
    def from_reference(cls, ref: GraspReference) -> DGraspGoal:
        """The label's wrist pose re-expressed in its object frame; keypoints are already there."""
        wrist_rot = frames.rotation(ref.object_quat).inv() * frames.rotation(ref.wrist_quat)
        return cls(ref.keypoints, ref.finger_pose,
                   frames.to_local(ref.wrist_pos, ref.object_pos, ref.object_quat),
                   frames.quat_of(wrist_rot), ref.target_contacts)


@dataclass(frozen=True, eq=False)
class DGraspState:
    """One simulation state, all in the WORLD frame.

    qpos (51,): hand joint vector (wrist position, wrist intrinsic XYZ Euler, 45 finger angles).
    wrist_vel (6,): wrist linear [m/s] then angular [rad/s] velocity. finger_vel (45,) [rad/s].
    wrist_pos (3,), wrist_quat (4,): palm frame pose. object_pos (3,), object_quat (4,): object pose.
    object_vel (6,): object linear then angular velocity. link_forces (16,): contact force (or
    impulse) magnitude of each contact link on the object, >= 0. keypoints (21, 3): current keypoints.
    ``wrist_rot``, ``object_rot`` (3, 3): the rotation matrices of wrist_quat and object_quat, derived.
    ArtiGrasp (:mod:`hoi_gym.tasks.artigrasp`) passes the part a hand works on as the object.
    """

    qpos: np.ndarray
    wrist_vel: np.ndarray
    finger_vel: np.ndarray
    wrist_pos: np.ndarray
    wrist_quat: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray
    object_vel: np.ndarray
    link_forces: np.ndarray
    keypoints: np.ndarray
    wrist_rot: np.ndarray = field(init=False, repr=False)
    object_rot: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _set_arrays(self, {
            "qpos": (HAND_DOF,), "wrist_vel": (6,), "finger_vel": (N_FINGER_DOF,), "wrist_pos": (3,),
            "wrist_quat": (4,), "object_pos": (3,), "object_quat": (4,), "object_vel": (6,),
            "link_forces": (N_CONTACT_LINKS,), "keypoints": (N_KEYPOINTS, 3),
        })
        object.__setattr__(self, "wrist_rot", frames.matrix(self.wrist_quat))
        object.__setattr__(self, "object_rot", frames.matrix(self.object_quat))

    @classmethod
    def trusted(cls, **arrays: np.ndarray) -> DGraspState:
        """A state of fresh float64 arrays of the shapes above, the two rotation matrices included,
        kept as given: no copies, no checks. For a caller that builds them so every step (the env,
        from MuJoCo's xmat, which is mju_quat2Mat of xquat); everyone else constructs it checked."""
        state = object.__new__(cls)
        state.__dict__.update(arrays)  # what the frozen __init__ does, less its checks
        return state


# ---------------------------------------------------------------------------------------- goals

def keypoint_offsets(state: DGraspState, goal: DGraspGoal) -> np.ndarray:
    """(21, 3) x̄ − x in the WORLD frame: the object-frame targets mapped through the current object
    pose, minus the current keypoints."""
    return frames.to_world_unchecked(goal.keypoints, state.object_pos, state.object_rot) - state.keypoints


def pose_error(state: DGraspState, goal: DGraspGoal) -> np.ndarray:
    """(48,) g̃_q = q̄ − q: object-relative wrist Euler error (3), then finger angle error (45).

    The wrist part is Euler(target wrist in the object frame) − Euler(current wrist in the object
    frame), intrinsic XYZ, wrapped to [-pi, pi).
    """
    error = np.empty(3 + N_FINGER_DOF)
    error[:3] = wrist_euler_error(goal.wrist_euler.tolist(), state.object_quat.tolist(), state.wrist_quat.tolist())
    np.subtract(goal.finger_pose, state.qpos[6:], out=error[3:])
    return error


def wrist_euler_error(goal_euler: list[float], object_quat: list[float], wrist_quat: list[float]) -> list[float]:
    """:func:`pose_error`'s wrist part, 3 floats: the target wrist's intrinsic XYZ Euler angles in
    the object frame (``goal_euler``, 3 floats) minus the current wrist's (from the WORLD wxyz
    quaternions, 4 floats each), wrapped to [-pi, pi)."""
    # interpretation: the reference code does not wrap this difference; wrapping removes 2*pi jumps
    current = frames.relative_euler_xyz_of(object_quat, wrist_quat)
    # wrap_angle on floats, inlined: cheaper for 3
    return [(g - c + math.pi) % _TWO_PI - math.pi for g, c in zip(goal_euler, current)]


_TWO_PI = 2 * math.pi  # wrap_angle's period, as it computes it

# -------------------------------------------------------------------------------------- rewards

@dataclass(frozen=True)
class RewardWeights:
    """Weights of r = Σ w_term r_term, SPEC defaults. r_reg is split into its three parts: the object
    linear velocity (1.0) and the wrist linear and angular velocities (0.5 each), with w_reg = 1."""

    position: float = 2.0                  # w_x: keypoint position reward r_x
    pose: float = 0.1                      # w_q: joint pose reward r_q
    contact: float = 1.0                   # w_c: contact reward r_c
    impulse: float = 2.0                   # w_i: impulse reward on the target links, capped at λ m_o
    object_velocity: float = 1.0           # w_reg part: object linear velocity penalty
    wrist_linear_velocity: float = 0.5     # w_reg part: wrist linear velocity penalty
    wrist_angular_velocity: float = 0.5    # w_reg part: wrist angular velocity penalty


REWARD_TERMS = tuple(f.name for f in fields(RewardWeights))


class GoalErrors(NamedTuple):
    """What Φ, the reward and the env's info share: keypoint offsets x̄ − x (21, 3), world frame,
    the pose error g̃_q (48,), the links touching the object (16,) bool and the
    :func:`matched_contacts` among them. Compute once per step with :func:`goal_errors`."""

    offsets: np.ndarray
    pose: np.ndarray
    touching: np.ndarray
    matched: np.ndarray


def goal_errors(state: DGraspState, goal: DGraspGoal) -> GoalErrors:
    """:class:`GoalErrors` of ``state`` against ``goal``."""
    touching = imitation.touching(state.link_forces)
    return GoalErrors(keypoint_offsets(state, goal), pose_error(state, goal), touching,
                      goal.target_contacts & touching)


def reward_terms(state: DGraspState, goal: DGraspGoal, object_mass: float,
                 impulse_cap_per_kg: float = IMPULSE_CAP_PER_KG,
                 errors: GoalErrors | None = None) -> dict[str, float]:
    """The unweighted, clipped reward terms of SPEC §1, keyed by :data:`REWARD_TERMS`.
    ``errors``: this step's :func:`goal_errors`, if already computed."""
    return dict(zip(REWARD_TERMS, reward_terms_unchecked(state, goal, object_mass, impulse_cap_per_kg,
                                                errors or goal_errors(state, goal))))


def reward_terms_unchecked(state: DGraspState, goal: DGraspGoal, object_mass: float, impulse_cap_per_kg: float,
                  errors: GoalErrors) -> tuple[float, ...]:
    """:func:`reward_terms` as a tuple of floats in :data:`REWARD_TERMS` order."""
    # interpretation: "object velocity in wrist frame" is the object's world linear velocity rotated
    # into the wrist frame (as the reference code), not its velocity relative to the moving wrist
    object_vel, wrist_vel = state.object_vel.tolist(), state.wrist_vel.tolist()
    return (imitation.position_reward_unchecked(errors.offsets), imitation.pose_reward_unchecked(errors.pose),
            imitation.contact_reward_unchecked(goal.target_contacts, errors.matched),
            imitation.impulse_reward_unchecked(goal.target_contacts, state.link_forces, object_mass, impulse_cap_per_kg),
            imitation.velocity_penalty_unchecked(*object_vel[:3]), imitation.velocity_penalty_unchecked(*wrist_vel[:3]),
            imitation.velocity_penalty_unchecked(*wrist_vel[3:]))


_REWARD_KEYS = {name: f"reward_{name}" for name in REWARD_TERMS}


def reward(terms: dict[str, float],
           weights: RewardWeights = RewardWeights()) -> tuple[float, dict[str, float]]:
    """Total reward and the weighted terms as ``reward_<term>`` (the same keys every step)."""
    if terms.keys() != _REWARD_KEYS.keys():
        raise ValueError(f"reward terms: expected keys {REWARD_TERMS}, got {tuple(terms)}")
    return reward_unchecked(tuple(float(terms[name]) for name in REWARD_TERMS), weight_values(weights))


def weight_values(weights: RewardWeights) -> tuple[float, ...]:
    """The weights in :data:`REWARD_TERMS` order."""
    return tuple(getattr(weights, name) for name in REWARD_TERMS)


def reward_unchecked(terms: tuple[float, ...], weights: tuple[float, ...]) -> tuple[float, dict[str, float]]:
    """:func:`reward` on the terms and the :func:`weight_values`, both in :data:`REWARD_TERMS` order."""
    weighted = {key: w * t for key, w, t in zip(_REWARD_KEYS.values(), weights, terms)}
    return float(sum(weighted.values())), weighted


# ------------------------------------------------------------------------------------- features

def layout(blocks: tuple[tuple[str, int], ...]) -> dict[str, slice]:
    """A feature vector's slices: the (name, size) blocks laid end to end, in order."""
    out, start = {}, 0
    for name, size in blocks:
        out[name] = slice(start, start + size)
        start += size
    return out


# Φ(s, D) in SPEC order ("Reference layout (279 dims)"); ``~`` = in the wrist frame
FEATURE_LAYOUT = layout((
    ("qpos", HAND_DOF),                       # q, joint vector as simulated
    ("wrist_velocity", 6),                    # ~ wrist linear, angular velocity
    ("finger_velocity", N_FINGER_DOF),        # finger joint velocities
    ("keypoint_goal", 3 * N_KEYPOINTS),       # ~ g_x = x̄ − x per keypoint
    ("pose_goal", 3 + N_FINGER_DOF),          # g_q, see pose_error
    ("wrist_object_position", 3),             # ~ wrist position − object position
    ("object_velocity", 6),                   # ~ object linear, angular velocity
    ("target_contacts", N_CONTACT_LINKS),     # ḡ_c
    ("link_forces", N_CONTACT_LINKS),         # f ("impulses")
    ("matched_contacts", N_CONTACT_LINKS),    # 1[f > 0 ∧ ḡ_c]
    ("object_displacement", 3),               # ~ object position − object start position
    ("height_above_table", 3),                # ~ (0, 0, wrist z − table top z)
    ("object_euler", 3),                      # intrinsic XYZ Euler of the object in the wrist frame
))
FEATURE_DIM = 279
# the blocks of Φ in the order dgrasp_features computes them (first the world 3-vectors it rotates
# into the wrist frame in one product), and Φ = computed[_FROM_COMPUTED]
_COMPUTED_ORDER = ("wrist_velocity", "keypoint_goal", "wrist_object_position", "object_velocity",
                   "object_displacement", "height_above_table", "qpos", "finger_velocity", "pose_goal",
                   "target_contacts", "link_forces", "matched_contacts", "object_euler")
_FROM_COMPUTED = np.argsort(np.concatenate([np.arange(FEATURE_DIM)[FEATURE_LAYOUT[name]]
                                            for name in _COMPUTED_ORDER]))

# the state s without the feature layer (raw-state ablation), all WORLD frame: 138 dims
RAW_LAYOUT = layout((
    ("qpos", HAND_DOF),
    ("wrist_velocity", 6),
    ("finger_velocity", N_FINGER_DOF),
    ("link_forces", N_CONTACT_LINKS),
    ("wrist_pose", 7),                        # position, quaternion wxyz
    ("object_pose", 7),                       # position, quaternion wxyz
    ("object_velocity", 6),
))
RAW_DIM = 138


def dgrasp_features(state: DGraspState, goal: DGraspGoal, object_start_pos: np.ndarray,
                    table_height: float, errors: GoalErrors | None = None) -> np.ndarray:
    """Φ(s, D): float32 (279,) laid out as :data:`FEATURE_LAYOUT`. Not normalised.

    object_start_pos (3,): object position at the episode start (world). table_height: world z of
    the supporting surface's top. errors: this step's :func:`goal_errors`, if already computed.
    """
    return dgrasp_features_unchecked(state, goal, as_array("object_start_pos", object_start_pos, (3,)), float(table_height),
                            errors or goal_errors(state, goal))


def dgrasp_features_unchecked(state: DGraspState, goal: DGraspGoal, start: np.ndarray, table_height: float,
                     errors: GoalErrors) -> np.ndarray:
    """:func:`dgrasp_features` on a checked (3,) start position and a float table height."""
    # interpretation: "height above table" is the wrist's, as in the reference code: the world
    # vertical (0, 0, wrist z − table z) in the wrist frame (with wrist−object it gives the object's)
    world = np.concatenate([state.wrist_vel, errors.offsets.ravel(), state.wrist_pos - state.object_pos,
                            state.object_vel, state.object_pos - start,
                            (0.0, 0.0, state.wrist_pos[2] - table_height)])
    to_wrist = state.wrist_rot  # world row vectors v -> wrist frame: v @ R = (Rᵀ vᵀ)ᵀ
    return np.concatenate([
        world.reshape(-1, 3).dot(to_wrist).ravel(), state.qpos, state.finger_vel, errors.pose,
        goal.target_contacts, state.link_forces, errors.matched,
        frames.relative_euler_xyz(state.wrist_quat, state.object_quat)], dtype=np.float32)[_FROM_COMPUTED]


def raw_features(state: DGraspState) -> np.ndarray:
    """The raw state s (no goal, no frame change): float32 (138,) laid out as :data:`RAW_LAYOUT`."""
    return np.concatenate([state.qpos, state.wrist_vel, state.finger_vel, state.link_forces,
                           state.wrist_pos, state.wrist_quat, state.object_pos, state.object_quat,
                           state.object_vel]).astype(np.float32)


FLAT_GOAL_DIM = 6  # Flat-RL's goal observation, appended to Φ (or the raw state)


def flat_goal_features(state: DGraspState, goal_pos: np.ndarray, goal_quat: np.ndarray) -> np.ndarray:
    """Flat-RL's view of a 6D object goal (world position (3,), wxyz quaternion (4,)): float32 (6,),
    goal − object position (world), then the rotation vector of the goal orientation relative to the
    object's (:func:`hoi_gym.frames.relative_quat`), each as a row vector times the wrist rotation
    (v @ R_w, which takes a world vector into the wrist frame)."""
    to_wrist = state.wrist_rot
    turn = Rotation.from_quat(frames.relative_quat(state.object_quat, goal_quat)[[1, 2, 3, 0]])
    return np.concatenate([(goal_pos - state.object_pos) @ to_wrist, turn.as_rotvec() @ to_wrist]).astype(np.float32)


# -------------------------------------------------------------------------------------- actions

ACTION_SCALE_GROUPS = (0.001, 0.01, 0.015)  # the reference's residual scale: wrist position [m], rotation [rad], fingers [rad]


def action_scale(wrist_pos: float = ACTION_SCALE_GROUPS[0], wrist_rot: float = ACTION_SCALE_GROUPS[1],
                 finger: float = ACTION_SCALE_GROUPS[2]) -> np.ndarray:
    """(51,) residual scale per joint: wrist position [m], wrist rotation [rad], fingers [rad]."""
    return np.concatenate([np.full(3, wrist_pos), np.full(3, wrist_rot), np.full(N_FINGER_DOF, finger)])


ACTION_SCALE = action_scale()
ACTION_SCALE.setflags(write=False)


def wrist_guidance_target(wrist_pos_object: np.ndarray, object_pos: np.ndarray,
                          object_rot: np.ndarray) -> np.ndarray:
    """(3,) world wrist-position bias q_b = x̄_h: the label wrist position (OBJECT frame, e.g.
    ``DGraspGoal.wrist_pos``) carried along by the current object pose; object_rot: the object's
    (4,) wxyz quaternion or (3, 3) rotation matrix."""
    rot = np.asarray(object_rot, dtype=np.float64)
    if rot.shape not in ((4,), (3, 3)):
        raise ValueError(f"object_rot: expected shape (4,) or (3, 3), got {rot.shape}")
    return wrist_guidance_target_unchecked(as_array("wrist_pos_object", wrist_pos_object, (3,)),
                                  as_array("object_pos", object_pos, (3,)), frames.as_matrix(rot))


def wrist_guidance_target_unchecked(wrist_pos_object: np.ndarray, object_pos: np.ndarray,
                           object_mat: np.ndarray) -> np.ndarray:
    """:func:`wrist_guidance_target` on float64 arrays, the object's (3, 3) rotation matrix."""
    return frames.to_world_unchecked(wrist_pos_object, object_pos, object_mat)


def action_base(qpos: np.ndarray, wrist: np.ndarray | None = None) -> np.ndarray:
    """(51,) PD bias q_b: the current joint vector, its first 3 (wrist position) or 6 (wrist
    position and Euler) entries replaced by ``wrist`` when given (wrist guidance, motion synthesis)."""
    q = as_array("qpos", qpos, (HAND_DOF,))
    if wrist is None:
        return action_base_unchecked(q, None)
    w = np.asarray(wrist, dtype=np.float64)
    if w.shape not in ((3,), (6,)):
        raise ValueError(f"wrist: expected shape (3,) or (6,), got {w.shape}")
    return action_base_unchecked(q, w)


def action_base_unchecked(qpos: np.ndarray, wrist: np.ndarray | None) -> np.ndarray:
    """:func:`action_base` on a checked qpos and wrist (a copy of qpos, the wrist written in)."""
    base = qpos.copy()
    if wrist is not None:
        base[:len(wrist)] = wrist
    return base


def pd_targets(action: np.ndarray, base: np.ndarray, limits: np.ndarray,
               scale: np.ndarray = ACTION_SCALE, bound: float = 1.0) -> np.ndarray:
    """(51,) PD targets q_ref = q_b + scale · a, clipped to the joint ``limits`` (51, 2).

    ``action`` (51,) is clipped to the action space [-bound, bound] first; NaN or inf raises
    ValueError. (The reference scales the raw network output and clips only the targets: a large
    ``bound`` is its behaviour.)
    """
    a = as_array("action", action, (HAND_DOF,))
    if not all_finite(a):
        raise ValueError("action: contains NaN or inf")
    lim = as_array("limits", limits, (HAND_DOF, 2))
    if not bound > 0:
        raise ValueError(f"bound: expected a positive action bound, got {bound}")
    return pd_targets_unchecked(a, as_array("base", base, (HAND_DOF,)), lim[:, 0], lim[:, 1],
                       as_array("scale", scale, (HAND_DOF,)), bound)


_NO_ACTION = np.zeros(HAND_DOF)


def all_finite(action: np.ndarray) -> bool:
    """Whether a (51,) float64 action has no NaN or inf: its product with zeros is NaN if it has
    one (0 · inf is NaN), a test cheaper than np.isfinite(action).all()."""
    return not math.isnan(action.dot(_NO_ACTION))


def pd_targets_unchecked(action: np.ndarray, base: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                scale: np.ndarray, bound: float = 1.0) -> np.ndarray:
    """:func:`pd_targets` on checked, finite arrays, the limits as (51,) lower and upper bounds."""
    # np.minimum(np.maximum(...)) is np.clip less its dispatch overhead
    clipped = np.minimum(np.maximum(action, -bound), bound)
    return np.minimum(np.maximum(base + scale * clipped, lower), upper)


# ----------------------------------------------------------------------------- motion synthesis

def motion_ramps(k: int) -> tuple[float, float]:
    """(β_position, β_rotation) at step k >= 0 of the motion-synthesis phase: min(1, 0.001 k),
    min(1, 0.0005 k)."""
    if k < 0:
        raise ValueError(f"k: expected a step >= 0, got {k}")
    return min(1.0, BETA_RATES[0] * k), min(1.0, BETA_RATES[1] * k)


def motion_synthesis_target(wrist_pos: np.ndarray, wrist_quat: np.ndarray, object_pos: np.ndarray,
                            object_quat: np.ndarray, goal_pos: np.ndarray, goal_quat: np.ndarray,
                            k: int) -> tuple[np.ndarray, np.ndarray]:
    """Wrist target T_pd = T_h + β ΔT_o, ΔT_o = T_g − T_o (all WORLD frame), at phase step k.

    Position: p_h + β_p (p_g − p_o). Rotation: the world rotation ΔR = R_g R_oᵀ that takes the object
    to its goal, taken a fraction β_r along its geodesic and applied to the wrist:
    R_pd = Exp(β_r Log ΔR) R_h. Returns (position (3,), quaternion (4,) wxyz).
    """
    # interpretation: the reference adds Euler differences to the wrist Euler angles; we compose rotations
    beta_pos, beta_rot = motion_ramps(k)
    pos = (as_array("wrist_pos", wrist_pos, (3,))
           + beta_pos * (as_array("goal_pos", goal_pos, (3,)) - as_array("object_pos", object_pos, (3,))))
    # MuJoCo's quaternion functions, not scipy: this runs every motion step (about 10x cheaper)
    inverse, delta, turn, quat = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    mujoco.mju_negQuat(inverse, _unit("object_quat", object_quat))
    mujoco.mju_mulQuat(delta, _unit("goal_quat", goal_quat), inverse)
    rotvec = np.empty(3)
    mujoco.mju_quat2Vel(rotvec, delta, 1.0)  # axis * angle, angle in [-pi, pi]
    angle = float(np.linalg.norm(rotvec))
    if angle > 0.0:
        mujoco.mju_axisAngle2Quat(turn, rotvec / angle, beta_rot * angle)
    else:
        turn[:] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mju_mulQuat(quat, turn, _unit("wrist_quat", wrist_quat))
    return pos, quat if quat[0] >= 0 else -quat  # w >= 0, as frames.quat_of


def motion_wrist_targets(wrist_pos: np.ndarray, wrist_quat: np.ndarray, object_pos: np.ndarray,
                         object_quat: np.ndarray, goal_pos: np.ndarray, goal_quat: np.ndarray, k: int,
                         wrist_euler: np.ndarray) -> np.ndarray:
    """(6,) the wrist's PD targets (position, intrinsic XYZ Euler) from the motion module at phase
    step k: :func:`motion_synthesis_target` (poses WORLD), its rotation as the Euler angles nearest
    the wrist joints' current ``wrist_euler`` (3,) (:func:`euler_xyz_near`), rate-limited
    (:func:`rate_limited_euler`)."""
    pos, quat = motion_synthesis_target(wrist_pos, wrist_quat, object_pos, object_quat, goal_pos, goal_quat, k)
    return np.concatenate([pos, rate_limited_euler(wrist_euler, euler_xyz_near(quat, wrist_euler))])


def _unit(name: str, quat) -> np.ndarray:
    """A (4,) wxyz quaternion, normalized (scipy's Rotation normalizes its input too)."""
    q = as_array(name, quat, (4,))
    norm = np.linalg.norm(q)
    if not norm > 0:
        raise ValueError(f"{name}: not a rotation quaternion, got {q}")
    return q / norm


def euler_xyz_near(quat: np.ndarray, near: np.ndarray) -> np.ndarray:
    """(3,) intrinsic XYZ Euler angles of ``quat`` closest to the angles ``near`` (3,), e.g. the
    wrist joints' current values, so a PD target does not swing the wrist the long way round.

    Picks between the two Euler solutions (a, b, c) and (a + pi, pi − b, c + pi), each angle
    shifted by a multiple of 2 pi to lie within pi of ``near``.
    """
    ref = as_array("near", near, (3,))
    a, b, c = frames.euler_xyz_from_quat(as_array("quat", quat, (4,)))
    candidates = np.array([[a, b, c], [a + np.pi, np.pi - b, c + np.pi]])
    candidates = ref + wrap_angle(candidates - ref)
    return candidates[np.argmin(np.linalg.norm(candidates - ref, axis=1))]


# ------------------------------------------------------------------------------ episode rules

START_POSES = ("pregrasp", "open")
RESET_LIFT = 0.01  # the reference runner's constant +1 cm on the start wrist z [m]
MOTION_WRIST_KP = 500.0  # wrist translation gain during motion synthesis
MAX_WRIST_TURN = 0.05  # largest change of a wrist Euler target per control step [rad] (1.7 rad/s)
FEED_FORWARD_PER_KG = 10.0  # upward force on the palm during motion synthesis [N / kg of object]
GOAL_RANGES = {  # SPEC motion test: |xy| <= 0.2 m, z 0.01-0.3 m above the start, rotation bound
    "easy": dict(xy=0.2, z=(0.01, 0.3), rotation=0.5),
    "hard": dict(xy=0.2, z=(0.01, 0.3), rotation=1.2),
    # not SPEC's: the goal is the start pose, so the wrist holds still: the success protocol's episode
    "hold": dict(xy=0.0, z=(0.0, 0.0), rotation=0.0),
}


def grasp_success(achieved: np.ndarray, contact_ratio: float) -> bool:
    """The grasp phase's success: the thumb and at least half of the target links touch the
    object. achieved (16,) bool: the links touching; contact_ratio: matched / target links."""
    return bool(contact_ratio >= 0.5 and np.count_nonzero(achieved[THUMB_LINKS]))  # the cheap test first


def start_pose(mode: str, reference: GraspReference, object_centre: np.ndarray, limits: np.ndarray,
               rng: np.random.Generator, noise_pos: float, noise_rot: float, lift: float = RESET_LIFT,
               distance: float = 0.1) -> np.ndarray:
    """(51,) an episode's start joint vector on ``reference``, with its reset noise, clipped to the
    joint ``limits`` (51, 2).

    'pregrasp': the reference's ``start_qpos`` (D-Grasp's ``qpos_reset``; the median pre-grasp of
    :mod:`hoi_gym.grasps.pregrasp` when it has none), the wrist ``lift`` [m] higher; noise: wrist
    x, y ±``noise_pos``, all 48 angles ±``noise_rot``. 'open': the open hand ``distance`` [m]
    behind the label wrist along ``object_centre`` (world, (3,)) → wrist; noise on the wrist x, y and
    its three angles only. ``rng`` draws the position noise first, then the angles.
    """
    if mode == "pregrasp":
        q = (reference.start_qpos.copy() if reference.start_qpos is not None
             else pregrasp.median_pregrasp(reference.qpos, reference.wrist_quat))
        q[2] += lift
    else:
        away = reference.wrist_pos - object_centre
        away /= max(np.linalg.norm(away), 1e-9)
        q = reference.qpos.copy()
        q[:3] += distance * away
        q[6:] = open_pose()
    angles = HAND_DOF - 3 if mode == "pregrasp" else 3  # with the fingers, or the wrist only
    q[:2] += rng.uniform(-noise_pos, noise_pos, 2)
    q[3:3 + angles] += rng.uniform(-noise_rot, noise_rot, angles)
    return np.clip(q, limits[:, 0], limits[:, 1])


def sample_goal(rng: np.random.Generator, object_pos: np.ndarray, object_quat: np.ndarray,
                goal_range: str | Mapping = "easy") -> tuple[np.ndarray, np.ndarray]:
    """A random motion goal of the SPEC's ``goal_range`` set (a name of :data:`GOAL_RANGES`, or a
    dict like its entries) around the object's start pose (world position (3,), wxyz quaternion
    (4,)): uniform over the disc |xy| <= r and the height band above it, turned by a uniform angle
    up to the set's bound about a uniform axis. Returns (pos, quat)."""
    r = GOAL_RANGES[goal_range] if isinstance(goal_range, str) else goal_range
    radius, angle = r["xy"] * np.sqrt(rng.uniform()), rng.uniform(0, 2 * np.pi)
    offset = np.array([radius * np.cos(angle), radius * np.sin(angle), rng.uniform(*r["z"])])
    axis = rng.normal(size=3)
    turn = Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.uniform(0, r["rotation"]))
    return object_pos + offset, frames.quat_of(turn * frames.rotation(object_quat))


def rate_limited_euler(current: np.ndarray, target: np.ndarray, max_turn: float = MAX_WRIST_TURN) -> np.ndarray:
    """(3,) wrist Euler targets moved from ``current`` towards ``target`` by at most ``max_turn``
    per angle: near the XYZ-Euler singularity (y = ±pi/2) a target's angles jump, and a PD step
    across such a jump blows the wrist up."""
    return current + np.clip(target - current, -max_turn, max_turn)
