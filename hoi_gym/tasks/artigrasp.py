"""ArtiGrasp (SPEC §2) as pure numpy functions: the hinge geometry, one hand's features
Φ = (H, O, G) with the articulation information I_art, the reward r = r_im + r_task, the hand
roles and which reward terms each uses, and the evaluation targets. The metrics are in
:mod:`hoi_gym.metrics`.

Frames: *world* is the simulation frame; the *wrist frame* the palm body frame; the *base frame*
the articulated object's frame (the asset's object frame, carried by its base body); the *top
frame* the top body's, which at hinge angle ω is the base frame turned by ω about the hinge line
(:func:`part_pose`). Each hand works on one *part* (SPEC: goals "in the frame of the part being
manipulated"; the reference: right hand top, left hand base): its goal is a
:class:`~hoi_gym.tasks.dgrasp.DGraspGoal` in that part's frame and its
:class:`~hoi_gym.tasks.dgrasp.DGraspState` holds that part's world pose and velocity as the
object, so D-Grasp's :func:`~hoi_gym.tasks.dgrasp.goal_errors` (keypoint offsets, pose error,
contacts) and the shared :mod:`~hoi_gym.tasks.imitation` terms apply unchanged. Quaternions are
(4,) wxyz; metres, radians, seconds, kilograms.

Reference code: zdchan/artigrasp, ``raisimGymTorch/raisimGymTorch/env/envs/general_two`` (stage 3:
both hands, free base): ``Environment.hpp`` (features, reward terms per hand kind),
``cfgs/cfg_reg.yaml`` (weights), ``runner.py`` (the ±10 clip); ``floating_evaluation/runner_eval.py``
(the evaluation targets).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from enum import Enum

import numpy as np

from hoi_gym import frames
from hoi_gym.checks import as_array, check_array, check_choice, check_finite, check_non_negative, check_unit_quat
from hoi_gym.hand import N_CONTACT_LINKS, N_FINGER_DOF, N_KEYPOINTS
from hoi_gym.objects.articulated import AXIS_TOLERANCE, PART_NAMES, ArticulatedAsset, hinge_transform
from hoi_gym.tasks import dgrasp, imitation
from hoi_gym.tasks.dgrasp import DGraspGoal, DGraspState, GoalErrors
from hoi_gym.tasks.imitation import IMPULSE_CAP_PER_KG, TERM_CLIP

REWARD_CLIP = 10.0  # the per-step reward is clipped to [-10, 10] (reference runner.py)


# ------------------------------------------------------------------------------------ geometry

def hinge_line(base_pos: np.ndarray, base_quat: np.ndarray, axis: np.ndarray,
               anchor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The hinge line in the WORLD frame: (a point (3,), the unit direction (3,)), from the base
    pose (position (3,), quaternion (4,)) and the line in the BASE frame (``axis`` (3,) unit,
    ``anchor`` (3,): :class:`~hoi_gym.objects.ArticulatedAsset`'s)."""
    rot = frames.matrix(check_unit_quat("base_quat", base_quat))
    point = frames.to_world(check_array("anchor", anchor, (3,)), check_array("base_pos", base_pos, (3,)), rot)
    return point, rot @ _unit_axis(axis)


def part_pose(part: str, base_pos: np.ndarray, base_quat: np.ndarray, axis: np.ndarray,
              anchor: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """WORLD pose (position (3,), quaternion (4,)) of ``part`` ("base" or "top") at hinge ``angle``
    [rad]: the base's is the base pose; the top's is the base pose times the turn by ``angle`` about
    the hinge line (``axis``, ``anchor`` in the BASE frame), as the scene's top body
    (:class:`hoi_gym.sim.parts.ArticulatedObject`; the top frame is the base frame at angle 0)."""
    check_choice("part", part, PART_NAMES)
    pos, quat = check_array("base_pos", base_pos, (3,)), check_unit_quat("base_quat", base_quat)
    if part == "base":
        return pos, quat
    turn, rot = hinge_transform(_unit_axis(axis), check_array("anchor", anchor, (3,)),
                                check_finite("angle", angle)), frames.matrix(quat)
    return pos + rot @ turn[:3, 3], frames.quat_from_matrix(rot @ turn[:3, :3])


def base_pose(part: str, part_pos: np.ndarray, part_quat: np.ndarray, axis: np.ndarray, anchor: np.ndarray,
              angle: float) -> tuple[np.ndarray, np.ndarray]:
    """WORLD pose (position (3,), quaternion (4,)) of the base given ``part``'s WORLD pose at hinge
    ``angle`` [rad]: the inverse of :func:`part_pose` (e.g. the base pose a reference, which records
    its part's pose, implies)."""
    check_choice("part", part, PART_NAMES)
    pos, quat = check_array("part_pos", part_pos, (3,)), check_unit_quat("part_quat", part_quat)
    if part == "base":
        return pos, quat
    turn = hinge_transform(_unit_axis(axis), check_array("anchor", anchor, (3,)), check_finite("angle", angle))
    rot = frames.matrix(quat) @ turn[:3, :3].T  # R_base = R_top T_rᵀ
    return pos - rot @ turn[:3, 3], frames.quat_from_matrix(rot)


def closest_point_on_axis(point: np.ndarray, line_point: np.ndarray, line_axis: np.ndarray) -> np.ndarray:
    """(3,) the point of the line (through ``line_point`` along the unit ``line_axis``) nearest to
    ``point``; all (3,), in one frame."""
    p, a = check_array("line_point", line_point, (3,)), _unit_axis(line_axis, "line_axis")
    return closest_point_on_axis_unchecked(check_array("point", point, (3,)), p, a)


def closest_point_on_axis_unchecked(point: np.ndarray, line_point: np.ndarray, line_axis: np.ndarray) -> np.ndarray:
    """:func:`closest_point_on_axis` on float64 arrays, ``line_axis`` unit."""
    return line_point + (point - line_point).dot(line_axis) * line_axis


def hinge_in_wrist(wrist_pos: np.ndarray, wrist_quat: np.ndarray, hinge_point: np.ndarray,
                   hinge_axis: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """I_art's geometry in the WRIST frame, from the wrist pose and the hinge line (all WORLD;
    :func:`hinge_line`): the axis direction (3,), the vector from the wrist to the nearest point of
    the hinge line (3,), and its length [m] (the wrist's distance to the line)."""
    rot = frames.matrix(check_unit_quat("wrist_quat", wrist_quat))
    return hinge_in_wrist_unchecked(check_array("wrist_pos", wrist_pos, (3,)), rot,
                                    check_array("hinge_point", hinge_point, (3,)), _unit_axis(hinge_axis, "hinge_axis"))


def hinge_in_wrist_unchecked(wrist_pos: np.ndarray, wrist_rot: np.ndarray, hinge_point: np.ndarray,
                             hinge_axis: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`hinge_in_wrist` on float64 arrays, the wrist's (3, 3) rotation matrix."""
    to_axis = closest_point_on_axis_unchecked(wrist_pos, hinge_point, hinge_axis) - wrist_pos
    both = np.empty((2, 3))  # np.stack's result, less its overhead
    both[0], both[1] = hinge_axis, to_axis
    both = both.dot(wrist_rot)  # world rows -> wrist frame: v @ R
    return both[0], both[1], math.sqrt(to_axis.dot(to_axis))


def _unit_axis(axis, name: str = "axis") -> np.ndarray:
    a = check_array(name, axis, (3,))
    norm = float(np.linalg.norm(a))
    if abs(norm - 1.0) > AXIS_TOLERANCE:
        raise ValueError(f"{name}: expected a unit vector, got {a.tolist()} (norm {norm:.6g})")
    return a / norm


# --------------------------------------------------------------------------------- state, goal

@dataclass(frozen=True, eq=False)
class ArticulationState:
    """The articulated object as Φ and r_task use it; WORLD frame unless said otherwise.

    base_pos (3,), base_quat (4,): the base frame's pose. base_vel (6,): the base's linear then
    angular velocity. angle [rad], angle_velocity [rad/s]: the hinge's ω and ω̇. axis (3,) unit,
    anchor (3,): the hinge line in the BASE frame (the asset's). top_mass, base_mass [kg]: m_top,
    m_base (a fixed-base stage may pass its base as 0 kg, as the reference's stage 1 does).
    ``hinge_point``, ``hinge_axis`` (3,): the hinge line in the world, derived (:func:`hinge_line`).
    """

    base_pos: np.ndarray
    base_quat: np.ndarray
    base_vel: np.ndarray
    angle: float
    angle_velocity: float
    axis: np.ndarray
    anchor: np.ndarray
    top_mass: float
    base_mass: float
    hinge_point: np.ndarray = field(init=False, repr=False)
    hinge_axis: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__  # frozen: store the checked, converted values (shapes, as DGraspState)
        for name, shape in (("base_pos", (3,)), ("base_quat", (4,)), ("base_vel", (6,)), ("axis", (3,)),
                            ("anchor", (3,))):
            set_(self, name, as_array(f"ArticulationState.{name}", getattr(self, name), shape, copy=True))
        if abs(math.sqrt(self.axis.dot(self.axis)) - 1.0) > AXIS_TOLERANCE:
            raise ValueError(f"ArticulationState.axis: expected a unit vector, got {self.axis.tolist()}")
        for name in ("angle", "angle_velocity"):
            set_(self, name, check_finite(f"ArticulationState.{name}", getattr(self, name)))
        for name in ("top_mass", "base_mass"):
            set_(self, name, check_non_negative(f"ArticulationState.{name}", getattr(self, name)))
        rot = frames.matrix(self.base_quat)  # as hinge_line, on the checked arrays
        set_(self, "hinge_point", frames.to_world_unchecked(self.anchor, self.base_pos, rot))
        set_(self, "hinge_axis", rot.dot(self.axis))

    @classmethod
    def trusted(cls, base_pos: np.ndarray, base_quat: np.ndarray, base_rot: np.ndarray, base_vel: np.ndarray,
                angle: float, angle_velocity: float, axis: np.ndarray, anchor: np.ndarray, top_mass: float,
                base_mass: float) -> ArticulationState:
        """A state of float64 arrays of the shapes above and floats, kept as given: no copies, no
        checks (arrays fresh, or buffers the caller overwrites only once done with the state);
        ``base_rot`` (3, 3) is the rotation matrix of ``base_quat`` (MuJoCo's xmat, which is
        mju_quat2Mat of xquat, as :func:`frames.matrix`). For the env, which reads them so every
        step; everyone else constructs it checked."""
        state = object.__new__(cls)
        state.__dict__.update(base_pos=base_pos, base_quat=base_quat, base_vel=base_vel, angle=angle,
                              angle_velocity=angle_velocity, axis=axis, anchor=anchor, top_mass=top_mass,
                              base_mass=base_mass, hinge_point=frames.to_world_unchecked(anchor, base_pos, base_rot),
                              hinge_axis=base_rot.dot(axis))  # what the frozen __init__ does, less its checks
        return state

    @classmethod
    def from_asset(cls, asset: ArticulatedAsset, base_pos: np.ndarray, base_quat: np.ndarray,
                   base_vel: np.ndarray, angle: float, angle_velocity: float) -> ArticulationState:
        """The state of ``asset`` (its hinge line and part masses) at this base pose and angle."""
        return cls(base_pos, base_quat, base_vel, angle, angle_velocity, asset.axis, asset.anchor,
                   asset.top.mass, asset.base.mass)

    @property
    def mass(self) -> float:
        """m_top + m_base [kg]: the impulse cap's mass."""
        return self.top_mass + self.base_mass


@dataclass(frozen=True, eq=False)
class ArtiGraspGoal:
    """One hand's goal: ``grasp``, its reference as a :class:`~hoi_gym.tasks.dgrasp.DGraspGoal` in
    the frame of ``part`` ("base" or "top"), and the target hinge angle ω̄ ``angle`` [rad] (SPEC:
    0 for grasping, random otherwise in training)."""

    grasp: DGraspGoal
    part: str
    angle: float

    def __post_init__(self) -> None:
        if not isinstance(self.grasp, DGraspGoal):
            raise TypeError(f"ArtiGraspGoal.grasp must be a DGraspGoal, got {type(self.grasp).__name__}")
        check_choice("ArtiGraspGoal.part", self.part, PART_NAMES)
        object.__setattr__(self, "angle", check_finite("ArtiGraspGoal.angle", self.angle))


# ------------------------------------------------------------------------------------- features

# Φ = (H, O, G) of one hand (SPEC §2), in SPEC's order; ``~`` = in the wrist frame, "part" = the
# part the hand works on. The reference (general_two/Environment.hpp) has the same blocks and size
# in another order: q, wrist velocity, q̇, g_x, g_q, O's position and velocity, contacts and forces,
# I_art (wrist-to-axis, length, m_base, m_top, axis), ω, ω̇, g_a.
FEATURE_LAYOUT = dgrasp.layout((
    # H: the hand
    ("finger_qpos", N_FINGER_DOF),            # q, finger joint angles
    ("finger_velocity", N_FINGER_DOF),        # q̇
    ("link_forces", N_CONTACT_LINKS),         # f, contact force (or impulse) of each link on the object
    ("wrist_velocity", 6),                    # wrist linear, angular velocity in the PART frame
    # O: the object's 7 DoF as (wrist − part position, ω), as the reference: the part's orientation
    # seen from the wrist is in g_x (targets fixed in the part) and the axis direction
    ("wrist_part_position", 3),               # ~ wrist position − part position
    ("angle", 1),                             # ω
    ("part_velocity", 6),                     # ~ part − wrist linear, angular velocity
    ("angle_velocity", 1),                    # ω̇
    ("axis_direction", 3),                    # I_art: ~ hinge direction
    ("wrist_to_axis", 3),                     # I_art: ~ wrist → nearest point of the hinge line
    ("axis_distance", 1),                     # I_art: its length
    ("top_mass", 1),                          # I_art: m_top (m_art)
    ("base_mass", 1),                         # I_art: m_base
    # G: the goals, targets in the PART frame
    ("pose_goal", 3 + N_FINGER_DOF),          # g̃_q = q̄ − q: wrist Euler relative to the part, fingers
    ("keypoint_goal", 3 * N_KEYPOINTS),       # ~ g̃_x = x̄ − x per keypoint
    ("target_contacts", N_CONTACT_LINKS),     # c̄
    ("contact_goal", N_CONTACT_LINKS),        # c̄ − c, c = 1[f > 0]
    ("angle_goal", 1),                        # g_a = ω̄ − ω
))
FEATURE_DIM = 276  # SPEC's reference size per hand
ART_INFO_BLOCKS = ("axis_direction", "wrist_to_axis", "axis_distance", "top_mass", "base_mass")  # I_art's blocks
ART_INFO_FEATURES = np.concatenate([np.arange(FEATURE_LAYOUT[b].start, FEATURE_LAYOUT[b].stop) for b in ART_INFO_BLOCKS])


def artigrasp_features(hand: DGraspState, goal: ArtiGraspGoal, obj: ArticulationState,
                       errors: GoalErrors | None = None) -> np.ndarray:
    """Φ(s, D) of one hand: float32 (276,) laid out as :data:`FEATURE_LAYOUT`. Not normalised.

    hand: the hand with the part ``goal.part`` as its object (pose and velocity, WORLD).
    obj: the articulated object. errors: this step's ``dgrasp.goal_errors(hand, goal.grasp)``.
    """
    errors = errors or dgrasp.goal_errors(hand, goal.grasp)
    # I_art as hinge_in_wrist_unchecked, its two vectors rotated with the others in one product
    to_axis = closest_point_on_axis_unchecked(hand.wrist_pos, obj.hinge_point, obj.hinge_axis) - hand.wrist_pos
    world = np.concatenate([hand.wrist_pos - hand.object_pos, hand.object_vel - hand.wrist_vel,
                            errors.offsets.ravel(), obj.hinge_axis, to_axis]).reshape(-1, 3)
    wrist = world.dot(hand.wrist_rot).ravel()  # world rows -> wrist frame: v @ R
    scalars = np.array((obj.angle, obj.angle_velocity, math.sqrt(to_axis.dot(to_axis)), obj.top_mass, obj.base_mass,
                        goal.angle - obj.angle))
    # deviation: SPEC's g_c = [c̄ | c̄ − c]; the reference has c̄ ⊙ c (the matched contacts) instead of c̄ − c
    target = goal.grasp.target_contacts.astype(np.float64)
    return np.concatenate([
        hand.qpos[6:], hand.finger_vel, hand.link_forces, hand.wrist_vel.reshape(2, 3).dot(hand.object_rot).ravel(),
        wrist[:3], scalars[:1], wrist[3:9], scalars[1:2], wrist[72:78], scalars[2:5],
        errors.pose, wrist[9:72], target, target - errors.touching.astype(np.float64), scalars[5:],
    ], dtype=np.float32)


# ----------------------------------------------------------------------------- roles, rewards

class Role(str, Enum):
    """What a hand does in an episode (SPEC §2; the reference's hand "kind" in brackets).

    GRASP [9]: grasp, with the object's base kept still. ARTICULATE [8]: turn the part to ω̄ (the
    reference counts this hand's contacts on the part it works on only). HOLD_STATIC [7]: the
    unused hand, held where it is (wrist kp 500), no reward. MOTION: D-Grasp motion synthesis
    drives the wrist, the policy holds the grasp (evaluation; the reference records no reward).
    """

    GRASP = "grasp"
    ARTICULATE = "articulate"
    HOLD_STATIC = "hold_static"
    MOTION = "motion"


@dataclass(frozen=True)
class RewardWeights:
    """Weights of r = r_im + r_task = Σ w_term r_term (SPEC §2; where SPEC gives a range, the
    reference's ``general_two/cfgs/cfg_reg.yaml``). Penalty terms are ≤ 0, their weights > 0."""

    position: float = 3.0                  # r_im: keypoint position, −Σ w_i ‖x̄_i − x_i‖²
    pose: float = 0.2                      # r_im: −‖g̃_q‖
    contact: float = 1.5                   # r_im: matched / target contacts
    impulse: float = 1.5                   # r_im: min(c̄ᵀ f, λ (m_top + m_base))
    object_velocity: float = 0.5           # r_im: −‖part linear velocity relative to the wrist‖²
    wrist_linear_velocity: float = 0.5     # r_im: −‖wrist linear velocity‖²
    wrist_angular_velocity: float = 0.2    # r_im: −‖wrist angular velocity‖²
    angle: float = 1.5                     # r_task: −|ω̄ − ω| (obj_angle_reward_)
    angle_velocity: float = 0.5            # r_task: −ω̇² (obj_avel_reward_)
    base_displacement: float = 0.2         # r_task: −‖base position − its start‖² (obj_pos_reward_)
    base_linear_velocity: float = 0.5      # r_task: −‖base linear velocity‖² (obj_vel_reward_)
    base_angular_velocity: float = 0.3     # r_task: −‖base angular velocity‖² (obj_qvel_reward_)


_ROLE_NAMES = tuple(role.value for role in Role)
REWARD_TERMS = tuple(f.name for f in fields(RewardWeights))
IMITATION_TERMS = REWARD_TERMS[:7]
BASE_TERMS = ("base_displacement", "base_linear_velocity", "base_angular_velocity")
# the terms each role gets (the others are 0), as the reference's kinds 9, 8, 7
ROLE_TERMS = {
    Role.GRASP: frozenset(IMITATION_TERMS + BASE_TERMS),
    Role.ARTICULATE: frozenset(REWARD_TERMS),
    Role.HOLD_STATIC: frozenset(),
    Role.MOTION: frozenset(IMITATION_TERMS),  # interpretation: D-Grasp's terms; the object is meant to move
}


def reward_terms(role: Role | str, hand: DGraspState, goal: ArtiGraspGoal, obj: ArticulationState,
                 base_start_pos: np.ndarray, impulse_cap_per_kg: float = IMPULSE_CAP_PER_KG,
                 errors: GoalErrors | None = None) -> dict[str, float]:
    """The unweighted reward terms of SPEC §2, keyed by :data:`REWARD_TERMS`, each clipped at
    >= -10; 0 for a term ``role`` does not get (:data:`ROLE_TERMS`).

    hand, goal, obj, errors: as :func:`artigrasp_features`. base_start_pos (3,): the base's WORLD
    position at the episode start. impulse_cap_per_kg: λ, the impulse cap per kg of m_top + m_base.
    """
    role = Role(check_choice("role", role, _ROLE_NAMES))
    start = as_array("base_start_pos", base_start_pos, (3,))
    errors = errors or dgrasp.goal_errors(hand, goal.grasp)
    return dict(zip(REWARD_TERMS, reward_terms_unchecked(role, hand, goal, obj, start, impulse_cap_per_kg, errors)))


def reward_terms_unchecked(role: Role, hand: DGraspState, goal: ArtiGraspGoal, obj: ArticulationState,
                           base_start_pos: np.ndarray, impulse_cap_per_kg: float,
                           errors: GoalErrors) -> tuple[float, ...]:
    """:func:`reward_terms` as a tuple of floats in :data:`REWARD_TERMS` order (``base_start_pos``
    float64 (3,))."""
    applies = ROLE_MASKS[role]
    if not any(applies):
        return NO_TERMS
    target = goal.grasp.target_contacts
    return terms_unchecked(
        applies, float(imitation.KEYPOINT_WEIGHTS.dot(errors.offsets.ravel() ** 2)), errors.pose.dot(errors.pose),
        imitation.contact_reward_unchecked(target, errors.matched), np.add.reduce(hand.link_forces[target]),
        impulse_cap_per_kg * obj.mass, hand.wrist_vel.tolist(), hand.object_vel.tolist(), goal.angle, obj,
        base_start_pos.tolist())


def terms_unchecked(applies: tuple[bool, ...], position: float, pose: float, contact: float, impulse: float,
                    impulse_cap: float, wrist: list[float], part: list[float], angle: float, obj: ArticulationState,
                    base_start: list[float]) -> tuple[float, ...]:
    """The terms of :func:`reward_terms_unchecked` from one hand's sums: ``position`` Σ_i w_i d_i²,
    ``pose`` ‖g̃_q‖², ``contact`` the contact reward, ``impulse`` c̄ᵀ f, ``impulse_cap`` λ (m_top +
    m_base); its wrist and part velocities (6 floats each, linear then angular), ω̄ ``angle``, the
    base's start (3 floats); ``applies``: the role's terms (:data:`ROLE_MASKS`)."""
    base = obj.base_vel.tolist()
    (x, y, z), (x0, y0, z0) = obj.base_pos.tolist(), base_start  # floats: numpy's differences, cheaper
    penalty = imitation.velocity_penalty_unchecked  # −‖v‖² of a 3-vector's components, clipped
    # interpretation: the wrist angular term is on the angular velocity (as D-Grasp's); the
    # reference's is on the wrist's Euler joint rates
    values = (
        max(TERM_CLIP, -position), max(TERM_CLIP, -math.sqrt(pose)), contact,
        max(TERM_CLIP, float(min(impulse, impulse_cap))),
        penalty(part[0] - wrist[0], part[1] - wrist[1], part[2] - wrist[2]), penalty(*wrist[:3]), penalty(*wrist[3:]),
        max(TERM_CLIP, -abs(angle - obj.angle)), max(TERM_CLIP, -obj.angle_velocity ** 2),
        penalty(x - x0, y - y0, z - z0), penalty(*base[:3]), penalty(*base[3:]),
    )
    return tuple([value if keep else 0.0 for value, keep in zip(values, applies)])


_REWARD_KEYS = {name: f"reward_{name}" for name in REWARD_TERMS}
ROLE_MASKS = {role: tuple(name in terms for name in REWARD_TERMS) for role, terms in ROLE_TERMS.items()}  # per term
NO_TERMS = (0.0,) * len(REWARD_TERMS)  # a role without reward terms (HOLD_STATIC)


def reward(terms: dict[str, float], weights: RewardWeights = RewardWeights()) -> tuple[float, dict[str, float]]:
    """The per-step reward Σ w_term r_term clipped to ±10, and the weighted terms as
    ``reward_<term>`` (the same keys every step, for ``info``)."""
    if terms.keys() != _REWARD_KEYS.keys():
        raise ValueError(f"reward terms: expected keys {REWARD_TERMS}, got {tuple(terms)}")
    return reward_unchecked(tuple(float(terms[name]) for name in REWARD_TERMS), weight_values(weights))


def weight_values(weights: RewardWeights) -> tuple[float, ...]:
    """The weights in :data:`REWARD_TERMS` order."""
    return tuple(getattr(weights, name) for name in REWARD_TERMS)


def reward_unchecked(terms: tuple[float, ...], weights: tuple[float, ...]) -> tuple[float, dict[str, float]]:
    """:func:`reward` on the terms and the :func:`weight_values`, both in :data:`REWARD_TERMS` order."""
    weighted = {key: w * t for key, w, t in zip(_REWARD_KEYS.values(), weights, terms)}
    return min(REWARD_CLIP, max(-REWARD_CLIP, sum(weighted.values()))), weighted


TRAINING_ANGLES = (0.5, 1.5)  # ω̄ of an articulating hand in training: uniform in this range [rad]


def target_angle(rng: np.random.Generator, role: Role | str, limits: tuple[float, float],
                 angles: tuple[float, float] = TRAINING_ANGLES) -> float:
    """ω̄ [rad] of one hand's training episode (SPEC §2): 0 for every role but ARTICULATE, which
    draws it uniformly from ``angles`` (low, high), clipped into the hinge ``limits`` (lower, upper)."""
    if Role(check_choice("role", role, _ROLE_NAMES)) is not Role.ARTICULATE:
        return 0.0
    low, high = (check_finite("angles", a) for a in angles)
    if not low <= high:
        raise ValueError(f"angles: expected (low, high) with low <= high, got {angles}")
    return float(np.clip(rng.uniform(low, high), *limits))


# ---------------------------------------------------------------------------- evaluation targets

ARTICULATION_TARGETS = (0.5, 0.75, 1.0, 1.25, 1.5)  # ω̄ [rad] of the articulation evaluation
N_RELOCATION_GOALS = 30
# interpretation: the reference lifts the goal 0.3 m above the start and adds offsets from files it
# does not publish; here D-Grasp's easy set (|xy| <= 0.2 m, turn <= 0.5 rad) around that lift
RELOCATION_RANGE = dict(xy=0.2, z=(0.2, 0.4), rotation=0.5)


def relocation_goals(seed: int, base_pos: np.ndarray, base_quat: np.ndarray,
                     n: int = N_RELOCATION_GOALS) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random 6D goals of the base around its start pose (WORLD position (3,), quaternion
    (4,)), drawn from :data:`RELOCATION_RANGE` with :func:`hoi_gym.tasks.dgrasp.sample_goal`, the
    same for the same ``seed``. Returns positions (n, 3) and quaternions (n, 4)."""
    pos, quat = check_array("base_pos", base_pos, (3,)), check_unit_quat("base_quat", base_quat)
    rng = np.random.default_rng(seed)
    goals = [dgrasp.sample_goal(rng, pos, quat, RELOCATION_RANGE) for _ in range(n)]
    return np.array([g[0] for g in goals]).reshape(n, 3), np.array([g[1] for g in goals]).reshape(n, 4)
