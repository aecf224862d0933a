"""Pre-grasp start poses: the analogue of D-Grasp's ``qpos_reset`` (an earlier motion-capture frame
of the same grasp) for synthesized references.

A start pose backs the wrist off along the reference's approach direction and opens the fingers
part of the way along the generator's own closing path: the four fingers' flexion hinges towards
the generator's open pre-shape, the thumb towards its stand-off (the pose it sweeps in from), so
that closing again moves every link onto the object from outside. Interpolating all 45 angles
towards the flat hand instead sweeps the opposed thumb back through the object (measured on the
bundled references: 4-14 mm penetration at 78% pre-shape).

Frames: world. The approach direction (object -> hand) is the palm-frame +y axis in the world,
the direction the generator slid the hand in along (:func:`hoi_gym.synthesis.generator.palm_rotation`).

The distribution (:class:`PregraspConfig`) reproduces the reference's figures (SPEC §1, measured on
its 376 train labels): wrist median 4.6 cm from the label wrist (10-90%: 2.1-7.3 cm), mostly back
along object -> wrist (cos 0.88) and +2.5 cm in z; fingers 78% of the way to the label; wrist
rotation median 0.32 rad off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym import frames
from hoi_gym.grasps import synthesis_poses
from hoi_gym.hand.poses import finger_index

_FLEXION = np.array([finger_index(f, j, 2) for f in range(4) for j in range(3)])  # four fingers' z hinges
_THUMB = slice(finger_index(4, 0, 0), finger_index(4, 2, 2) + 1)


@dataclass(frozen=True)
class PregraspConfig:
    """The start-pose distribution (uniform draws; medians and 10-90% ranges as the reference's)."""

    distance: tuple[float, float] = (0.0145, 0.0795)  # wrist back-off [m]: median 4.7, 10-90% 2.1-7.3 cm
    cone: float = 0.85  # half-angle of the back-off direction about the approach axis [rad] (mean cos 0.89)
    lift: tuple[float, float] = (0.0, 0.05)  # extra wrist z [m] (mean +2.5 cm) on table-supported labels
    preshape: tuple[float, float] = (0.70, 0.86)  # fraction of the way from open to the label (mean 0.78)
    rotation: tuple[float, float] = (0.15, 0.49)  # wrist rotation offset [rad] (median 0.32)


def approach_direction(wrist_quat: np.ndarray) -> np.ndarray:
    """(3,) unit vector, object -> hand: the palm-frame +y axis of ``wrist_quat`` (4, wxyz) in the world."""
    return frames.rotation(wrist_quat).apply([0.0, 1.0, 0.0])


def opening_pose(fingers: np.ndarray) -> np.ndarray:
    """(45,) the pose the generator closes ``fingers`` (45,) from: the four fingers' flexion at the
    open pre-shape (their spread kept), the thumb at its stand-off with the same opposition."""
    opened = np.asarray(fingers, dtype=np.float64).copy()
    opened[_FLEXION] = synthesis_poses.preshape()[_FLEXION]
    opened[_THUMB] = synthesis_poses.thumb_standoff(opened, float(fingers[finger_index(4, 0, 0)]))[_THUMB]
    return opened


def pregrasp_qpos(qpos: np.ndarray, offset: np.ndarray, preshape: float,
                  rotvec: np.ndarray | None = None) -> np.ndarray:
    """(51,) start pose for the label ``qpos`` (51,): wrist moved by ``offset`` (3,) [m, world],
    fingers ``preshape`` of the way from :func:`opening_pose` to the label (1 = the label), wrist
    rotated by ``rotvec`` (3,) [rad, world] about its own position."""
    wrist_pos, wrist_quat, fingers = qpos[:3], frames.quat_from_euler_xyz(qpos[3:6]), qpos[6:]
    q = np.array(qpos, dtype=np.float64)
    q[:3] = wrist_pos + offset
    if rotvec is not None:
        q[3:6] = frames.nearest_euler_xyz(Rotation.from_rotvec(rotvec) * frames.rotation(wrist_quat), qpos[3:6])
    opened = opening_pose(fingers)
    q[6:] = opened + preshape * (fingers - opened)
    return q


def sample_pregrasp(qpos: np.ndarray, wrist_quat: np.ndarray, rng: np.random.Generator,
                    supported: bool = True, config: PregraspConfig | None = None,
                    scale: float = 1.0) -> np.ndarray:
    """(51,) a start pose drawn from ``config`` for the label ``qpos`` (51,) with wrist
    orientation ``wrist_quat`` (4,); ``supported``: the label rests on the table (lift the wrist);
    ``scale`` multiplies the back-off (a caller that finds the start colliding retries larger)."""
    cfg = config or PregraspConfig()
    axis = approach_direction(wrist_quat)
    tilt = rng.normal(size=3)
    tilt -= axis * (tilt @ axis)
    tilt *= np.tan(rng.uniform(0.0, cfg.cone)) / max(np.linalg.norm(tilt), 1e-12)
    direction = (axis + tilt) / np.linalg.norm(axis + tilt)
    offset = scale * rng.uniform(*cfg.distance) * direction
    if supported:
        offset[2] += scale * rng.uniform(*cfg.lift)
    turn = rng.normal(size=3)
    turn *= rng.uniform(*cfg.rotation) / np.linalg.norm(turn)
    return pregrasp_qpos(qpos, offset, rng.uniform(*cfg.preshape), turn)


def median_pregrasp(qpos: np.ndarray, wrist_quat: np.ndarray, config: PregraspConfig | None = None) -> np.ndarray:
    """(51,) the start at the middle of ``config``'s draws for the label ``qpos`` (51,) with wrist
    orientation ``wrist_quat`` (4,): straight back along the approach, no lift, no wrist turn."""
    cfg = config or PregraspConfig()
    return pregrasp_qpos(qpos, float(np.mean(cfg.distance)) * approach_direction(wrist_quat), float(np.mean(cfg.preshape)))
