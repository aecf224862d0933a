"""Grasp and articulation references on articulated objects (ArtiGrasp, SPEC §2): the grasp generator
(:mod:`hoi_gym.synthesis.generator`) run on one part of an :class:`~hoi_gym.objects.ArticulatedAsset`.

Kinds (``GraspReference.kind``):

- ``"grasp"``: hold the object by one part (``part`` 'base', the default, or 'top'), made at hinge
  ``angle`` (default 0, closed).
- ``"articulate"``: a grasp on the top that turns it about the hinge, made at ``angle`` (default
  :data:`ARTICULATE_ANGLE`: a closed lid leaves the fingers nothing to hold from below).

Synthesis scene: the hand, the table and the :class:`~hoi_gym.sim.parts.ArticulatedObject`, its base
fixed in the canonical pose (object frame origin at (0, 0, table_height)), the hinge locked at the
reference angle (its range narrowed to that angle). Candidates are aimed at, placed against and
closed on the chosen part's geoms; the open and the closed hand may enter neither part (the slide-in
stops ``gap`` from whichever part comes first), penetration counts both parts, the contact checks
(thumb, fingers, opposition) the chosen part only. For "articulate", the aim point is the centroid
of the top's free edge (:func:`free_edge_centre`: the hull points at least ``FREE_EDGE`` of the
largest distance from the hinge axis), as a hand opens a lid at its front edge; for "grasp", the
centre of the part's bounding box. ``aim`` (a point in the object frame, within the part's bounds)
replaces either: where the part's bounding box is wider than the hand's span but a piece of it is
not, the candidates aim at that piece (the mixer's base is a foot 192 x 102 x 40 mm and a back
column 48 x 102 x 159 mm: aimed at the box centre, in the air above the foot under the head, the
open hand is mostly stopped short by the head or its thumb stand-off runs into the foot, and 1 of
20 calls of 25 placements per hand makes a grasp that holds (slip at most 50 mm); aimed at the
column, 7 of 20; :data:`hoi_gym.grasps.reference_sets.GRASP_AIMS`). The aim is only where
candidates are placed: the checks and the hold test are the same.

Closing and test (the generator's module docstring; the scenes of :func:`hold_scene`):

- "grasp": on the whole object, base free and hinge locked, as the rigid generator on a free object:
  closed without gravity and damped, then the hold test (squeeze 0.3 s without gravity, hold
  ``hold_time`` with it); slip is the part's displacement in the palm frame; the object's full mass
  hangs on the part. Target contacts: the links carrying force on either part.
- "articulate": base fixed, hinge free (its limits, damping, dry friction). Closed without gravity
  with the hinge damped like the free object at the top's centre of mass (``close_damping[0]`` x r²),
  so the top comes to rest where the hand's forces balance about the hinge; then the hinge-turn test
  (:func:`turn_test`): squeeze 0.3 s without gravity, then, with gravity, the wrist's PD targets
  follow the grasp carried about the hinge by ``turn`` (0.3 rad, opening; closing where the upper
  limit leaves no room) over ``turn_time`` (1 s), the fingers still closing under ``hold_torque``.
  Slip is how far the palm centre slid over the top (its displacement in the top's frame); a
  candidate is rejected (REJECTIONS key "turn") if that slide exceeds ``turn_slip`` (a quarter) of
  the palm centre's travel along the arc (the turn times its distance from the axis: a hand that
  does not hold the top slides all of it), and selected on the slide as on the hold test's slip.
  ``quality``: ``hold_slip_mm`` (the slide), ``turn_slip`` (slide / travel), ``turn_rad`` (the turn
  the top made). Target contacts: the links carrying force on the top.

References: ``object_pos`` / ``object_quat`` are the part's pose in the world, the keypoints are in
its frame (the top's frame is the object frame at angle 0 carried with the top), ``part``, ``kind``
and ``angle`` are recorded (:mod:`hoi_gym.grasps.reference`); approach directions are given in the
object (base) frame.

From ArtiGrasp's reference code (github.com/zdchan/artigrasp, ``raisimGymTorch/helper/label_gen_final.py``
and the environments' ``set_goals``), reproduced: the two label kinds per hand (its ``right_grasp`` /
``left_grasp`` / ``two_grasp`` and ``right_arti`` labels; its ``*_special`` labels, one hand grasping
while the other articulates, pair one of each); the object state of a label is a pose plus the hinge angle at
the grasp frame (its ``final_obj_pos``: base pose, quaternion, angle), grasp labels at angle 0;
keypoint goals in the frame of the manipulated part (its environments use the top's frame for the
right hand, the base's ("bottom") for the left; here the reference names its part); target
contacts over both parts for grasp labels, over the top only for articulation labels.
Not reproduced: its labels are ARCTIC motion-capture frames (``grasp_frame``, with an ``init_frame``
start) picked by hand, its pre-grasp starts are the fingers at 0.3 of the grasp and the wrist 10 cm
(15 cm for the ketchup lid) out from the object along its z-halved direction, and its grasp labels
on the ketchup and the phone keep the initial frame's angle (capped at 2.48 rad); here the labels are
synthesized, the pre-grasp starts are the generator's (:func:`hoi_gym.grasps.pregrasp.sample_pregrasp`)
and the angle is the caller's.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym import frames
from hoi_gym.checks import check_array, check_choice, check_in_range
from hoi_gym.grasps.reference import KINDS, GraspReference
from hoi_gym.hand.skeleton import MIRROR
from hoi_gym.objects import load_articulated
from hoi_gym.objects.articulated import PART_NAMES, ArticulatedAsset
from hoi_gym.sim.contacts import contact_pair_links, hand_contacts
from hoi_gym.sim.parts import ArticulatedIndex, HandIndex
from hoi_gym.sim.scene import hand_articulated_scene
from hoi_gym.sim.stepping import instabilities
from hoi_gym.synthesis.generator import (PALM_CENTRE, GeneratorConfig, HoldScene, SynthesisScene, cached_scene,
                                         check_request, hold_gains, squeeze, step_without_gravity, synthesize)

ARTICULATE_ANGLE = 0.5  # default angle of articulation references [rad] (clipped into the hinge limits)
FREE_EDGE = 0.75  # the top's free edge: hull points at least this fraction of the largest distance from the axis


def generate_articulated(asset: ArticulatedAsset | str, side: str = "right", kind: str = "grasp", n: int = 1,
                         seed: int = 0, part: str | None = None, angle: float | None = None,
                         approach: np.ndarray | None = None, config: GeneratorConfig | None = None,
                         aim: np.ndarray | None = None) -> list[GraspReference]:
    """Synthesize ``n`` references of ``kind`` ('grasp' or 'articulate') on an articulated object
    (the module docstring), with :func:`hoi_gym.synthesis.generate`'s search, checks and selection.

    asset: an ArticulatedAsset or a name :func:`hoi_gym.objects.load_articulated` loads
    ("arctic/laptop", "hinged/door/7", a URDF path). part: 'base' (default) or 'top' for 'grasp';
    'top' (default; the only one) for 'articulate'. angle: the hinge angle [rad] within the limits;
    default 0 for 'grasp', ARTICULATE_ANGLE (clipped into the limits) for 'articulate'. approach:
    (3,) unit vector in the object (base) frame from the object towards the hand; None samples one
    per reference. aim: (3,) point [m] in the object (base) frame, within the bounding box of
    ``part`` at ``angle``, that the candidates aim at (the palm centre, jittered by
    ``config.aim_jitter`` of the part's extents); None: the kind's default (module docstring).
    Bad arguments raise TypeError / ValueError before any work; a short call warns with a
    ShortfallWarning, as :func:`generate`."""
    if isinstance(asset, (str, os.PathLike)):
        asset = load_articulated(os.fspath(asset))
    if not isinstance(asset, ArticulatedAsset):
        raise TypeError("generate_articulated: asset must be an ArticulatedAsset or a name, "
                        f"got {type(asset).__name__}")
    kind = check_choice("kind", kind, KINDS)
    part = check_choice("part", part or ("top" if kind == "articulate" else "base"), PART_NAMES)
    if kind == "articulate" and part != "top":
        raise ValueError(f"generate_articulated: articulation references are on the top, got part {part!r}")
    lower, upper = asset.limits
    if angle is None:
        angle = float(np.clip(ARTICULATE_ANGLE if kind == "articulate" else 0.0, lower, upper))
    angle = check_in_range("angle", angle, lower, upper)
    approach = check_request("generate_articulated", n, approach)
    if aim is not None:
        aim = check_aim(asset, part, angle, aim)
    cfg = config or GeneratorConfig()
    key = None if aim is None else tuple(aim)
    ss = cached_scene((asset.name, part, kind, angle, side, cfg, key), asset,
                      lambda: synthesis_scene(asset, side, kind, part, angle, cfg, aim))
    return synthesize(ss, side, approach, n, seed, cfg)


def check_aim(asset: ArticulatedAsset, part: str, angle: float, aim) -> np.ndarray:
    """``aim`` as a finite (3,) point in the object frame (float64), or a ValueError unless it lies
    within the bounding box of ``part`` at hinge ``angle`` [rad] (object frame)."""
    aim = check_array("aim", aim, (3,))
    hull = getattr(asset, part).visual.convex_hull.vertices
    points = frames.to_world(hull, *part_pose(asset, part, angle, (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))))
    low, high = points.min(axis=0), points.max(axis=0)
    if np.any(aim < low) or np.any(aim > high):
        raise ValueError(f"generate_articulated: aim {aim.tolist()} is outside the {part}'s bounding box "
                         f"{np.round(low, 4).tolist()} .. {np.round(high, 4).tolist()} (object frame, m)")
    return aim


def synthesis_scene(asset: ArticulatedAsset, side: str, kind: str, part: str, angle: float,
                    cfg: GeneratorConfig, aim: np.ndarray | None = None) -> SynthesisScene:
    """The generator's scene (module docstring) of ``part`` of ``asset`` at hinge ``angle`` [rad]
    for references of ``kind``, and its hold scene (:func:`hold_scene`); ``aim`` (3,): the aim
    point in the object frame (None: the kind's default)."""
    held = dataclasses.replace(asset, rest_angle=angle)  # scenes start (and reset) at the reference angle
    base_pose = (np.array([0.0, 0.0, cfg.table_height]), np.array([1.0, 0.0, 0.0, 0.0]))
    scene = hand_articulated_scene(held, hands=(side,), pose=base_pose, table=cfg.table, table_height=cfg.table_height,
                                   fixed_base=True, floor=False)
    index: ArticulatedIndex = scene.parts[asset.name]
    scene.model.jnt_range[index.hinge] = angle  # locked: the label is a static pose on the object at `angle`
    body, other = (index.base, index.top) if part == "base" else (index.top, index.base)
    shape, pose = getattr(asset, part), part_pose(asset, part, angle, base_pose)
    if aim is not None:
        aim = frames.to_world(aim, *base_pose)
    elif kind == "articulate":
        aim = free_edge_centre(asset, frames.to_world(shape.visual.convex_hull.vertices, *pose), base_pose)
    hold = hold_scene(held, side, kind, part, base_pose, cfg)
    return SynthesisScene(scene, side, cfg, asset.name, body, shape, pose, hold, other_bodies=(other,),
                          reference={"part": part, "kind": kind, "angle": angle}, object_quat0=base_pose[1], centre=aim)


def hold_scene(asset: ArticulatedAsset, side: str, kind: str, part: str, base_pose: tuple,
               cfg: GeneratorConfig) -> HoldScene:
    """The hold test's scene (module docstring) of ``part`` of ``asset`` (at its rest angle) for
    ``kind``: the hand (:func:`generator.hold_gains`) and the object, for 'grasp' its base free and
    the hinge locked at the rest angle (the hold test), for 'articulate' its base fixed at
    ``base_pose`` (pos (3,), quat (4,)) and the hinge free (:func:`turn_test`); no table, no floor."""
    scene = hand_articulated_scene(asset, hands=(side,), pose=base_pose, table=False, floor=False,
                                   fixed_base=kind == "articulate")
    hold_gains(scene, side, cfg)
    index: ArticulatedIndex = scene.parts[asset.name]
    if kind == "grasp":
        scene.model.jnt_range[index.hinge] = asset.rest_angle
        return HoldScene(scene, PartGrip(asset, part, index, np.array([index.base, index.top])))
    axis, anchor = hinge_line(asset, base_pose)
    com = frames.to_world(asset.top.com, *part_pose(asset, "top", asset.rest_angle, base_pose))
    arm = com - anchor - axis * ((com - anchor) @ axis)  # the top's centre of mass from the hinge axis
    return HoldScene(scene, PartGrip(asset, part, index, np.array([index.top]), base_pose, float(arm @ arm)),
                     TurnTest())


@dataclass(frozen=True)
class PartGrip:
    """One part of an articulated object in a hold scene (a :class:`generator.Grip`): ``part`` of
    ``asset`` (hinge locked at its rest angle with a free base; free with the base fixed at
    ``base_pose``), the object's ``index``, the bodies whose contacts hold it, and with a fixed base
    the squared distance [m²] of the top's centre of mass from the hinge axis (``arm2``)."""

    asset: ArticulatedAsset
    part: str
    index: ArticulatedIndex
    contact_bodies: np.ndarray
    base_pose: tuple | None = None
    arm2: float = 0.0

    @property
    def body(self) -> int:
        return self.index.base if self.part == "base" else self.index.top

    def place(self, data: mujoco.MjData, pos: np.ndarray, quat: np.ndarray) -> None:
        """With a free base: the base where the part is at (pos, quat), the hinge at the rest angle;
        with a fixed base: the hinge at the angle that turns the top to ``quat`` (``pos`` follows)."""
        idx = self.index
        if idx.free_qpos is None:
            turn = frames.rotation(self.base_pose[1]).inv() * frames.rotation(quat)
            data.qpos[idx.hinge_qpos] = turn.as_rotvec() @ self.asset.axis
            return
        base = _matrix(pos, quat) @ np.linalg.inv(part_transform(self.asset, self.part, self.asset.rest_angle))
        data.qpos[idx.free_qpos:idx.free_qpos + 7] = [*base[:3, 3], *frames.quat_from_matrix(base[:3, :3])]
        data.qpos[idx.hinge_qpos] = self.asset.rest_angle

    def pose(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        mujoco.mj_kinematics(model, data)
        return data.xpos[self.body].copy(), data.xquat[self.body].copy()

    def damping(self, close_damping: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """The base's free dofs as a free rigid object's; a fixed base's hinge as the free object at
        the top's centre of mass (``close_damping[0]`` x ``arm2``)."""
        idx = self.index
        if idx.free_dof is None:
            return np.array([idx.hinge_dof]), np.array([close_damping[0] * self.arm2])
        return np.arange(idx.free_dof, idx.free_dof + 6), np.repeat(close_damping, 3)


class TurnTest:
    """The hinge-turn test (:func:`turn_test`) as the generator's candidate test: rejects a slide
    above ``turn_slip`` of the palm's travel."""

    rejection = "turn"

    def rejects(self, slip: float, figures: dict, cfg: GeneratorConfig) -> bool:
        return figures["turn_slip"] > cfg.turn_slip

    def __call__(self, hold: HoldScene, side: str, q: np.ndarray, object_pose: tuple, cfg: GeneratorConfig,
                 pinch: bool) -> tuple[float, np.ndarray, dict]:
        return turn_test(hold, side, q, object_pose, cfg, pinch=pinch)


def turn_test(hold: HoldScene, side: str, q: np.ndarray, object_pose: tuple, cfg: GeneratorConfig,
              settle: float = 0.3, pinch: bool = False) -> tuple[float, np.ndarray, dict]:
    """The hinge-turn test (module docstring) of hand pose ``q`` (51,) on the top of an
    'articulate' hold scene, placed at ``object_pose`` (the top's pos (3,), quat (4,)): squeeze for
    ``settle`` seconds without gravity, then, with gravity, drive the wrist along the grasp carried
    about the hinge by ``cfg.turn`` over ``cfg.turn_time`` (smooth start and stop). Returns the slide
    [m] of the palm centre over the top (inf if the physics blew up), the links (16,) bool that carry
    force on the top at the end (those of the squeeze if the top has left the hand) and
    ``{"turn_slip": the slide over the palm centre's travel along the arc, "turn_rad": the top's turn}``."""
    m, d = hold.scene.model, hold.scene.data
    grip: PartGrip = hold.grip
    body = squeeze(hold, side, q, object_pose, pinch)
    hand = hold.scene.hands[side]
    pairs = contact_pair_links(m, hand, grip.contact_bodies)
    unstable_before = instabilities(d)
    step_without_gravity(m, d, settle)
    squeezed = hand_contacts(m, d, hand, body, pairs)[0]
    start, angle = _palm_on(d, hand, body), float(d.qpos[grip.index.hinge_qpos])
    turn = cfg.turn if angle + cfg.turn <= grip.asset.limits[1] else -cfg.turn
    axis, anchor = hinge_line(grip.asset, grip.base_pose)
    arm = start - grip.asset.anchor  # the palm centre from the axis (the top's frame holds the hinge line too)
    travel = abs(turn) * float(np.linalg.norm(arm - grip.asset.axis * (arm @ grip.asset.axis)))
    wrist, euler = Rotation.from_euler("XYZ", q[3:6]), q[3:6]
    steps = max(1, round(cfg.turn_time / (m.opt.timestep * cfg.control_substeps)))
    for k in range(1, steps + 1):
        rot = Rotation.from_rotvec(axis * turn * 0.5 * (1.0 - np.cos(np.pi * k / steps)))
        euler = frames.nearest_euler_xyz(rot * wrist, euler)  # the wrist hinges turn the short way
        d.ctrl[hand.actuators[:6]] = np.concatenate([anchor + rot.apply(q[:3] - anchor), euler])
        mujoco.mj_step(m, d, cfg.control_substeps)
    if instabilities(d) > unstable_before:
        return float("inf"), squeezed, {}
    held = hand_contacts(m, d, hand, body, pairs)[0]
    slide = float(np.linalg.norm(_palm_on(d, hand, body) - start))
    figures = {"turn_slip": slide / max(travel, 1e-9), "turn_rad": float(d.qpos[grip.index.hinge_qpos]) - angle}
    return slide, held if held.any() else squeezed, figures


def _palm_on(d: mujoco.MjData, hand: HandIndex, body: int) -> np.ndarray:
    """(3,) the palm centre in the frame of ``body`` (after the last step's kinematics)."""
    point = PALM_CENTRE if hand.side == "right" else MIRROR @ PALM_CENTRE
    palm = d.xpos[hand.palm_body] + d.xmat[hand.palm_body].reshape(3, 3) @ point
    return frames.to_local(palm, d.xpos[body], d.xquat[body])


def part_transform(asset: ArticulatedAsset, part: str, angle: float) -> np.ndarray:
    """(4, 4) pose of ``part``'s frame in the base (object) frame at hinge ``angle`` [rad]."""
    return asset.top_transform(angle) if part == "top" else np.eye(4)


def part_pose(asset: ArticulatedAsset, part: str, angle: float, base_pose: tuple) -> tuple[np.ndarray, np.ndarray]:
    """World pos (3,), quat (4,) of ``part``'s frame at hinge ``angle`` [rad], the base at ``base_pose``."""
    world = _matrix(*base_pose) @ part_transform(asset, part, angle)
    return world[:3, 3].copy(), frames.quat_from_matrix(world[:3, :3])


def hinge_line(asset: ArticulatedAsset, base_pose: tuple) -> tuple[np.ndarray, np.ndarray]:
    """The hinge's unit axis (3,) and anchor (3,) in the world, the base at ``base_pose``."""
    rot = frames.as_matrix(base_pose[1])
    return rot @ asset.axis, frames.to_world(asset.anchor, base_pose[0], rot)


def free_edge_centre(asset: ArticulatedAsset, hull_points: np.ndarray, base_pose: tuple) -> np.ndarray:
    """(3,) the centroid of the top's hull points (world, (k, 3)) at least FREE_EDGE of the largest
    distance from the hinge axis: where a hand turning the top takes it."""
    axis, anchor = hinge_line(asset, base_pose)
    arm = hull_points - anchor
    distance = np.linalg.norm(arm - np.outer(arm @ axis, axis), axis=1)
    return hull_points[distance >= FREE_EDGE * distance.max()].mean(axis=0)


def _matrix(pos, quat) -> np.ndarray:
    """(4, 4) homogeneous transform of a pose (pos (3,), quat (4, wxyz))."""
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = frames.as_matrix(quat), pos
    return out
