"""Pre-grasp start poses: the pure functions, the distribution they draw from, and the generator's
clearance-checked starts."""

import numpy as np
import pytest

from hoi_gym import frames
from hoi_gym.grasps import load_reference_set, synthesis_poses
from hoi_gym.synthesis.generator import GeneratorConfig, _scene_for, complete_references, hold_test
from hoi_gym.grasps.pregrasp import (
    PregraspConfig, approach_direction, opening_pose, pregrasp_qpos, sample_pregrasp,
)
from hoi_gym.hand.poses import finger_index
from hoi_gym.objects import load_object

FLEXION = [finger_index(f, j, 2) for f in range(4) for j in range(3)]
THUMB = slice(finger_index(4, 0, 0), finger_index(4, 2, 2) + 1)


@pytest.fixture(scope="module")
def label():
    return load_reference_set("ycb", "right", "train")[0]


def test_opening_pose_opens_flexion_and_stands_the_thumb_off(label):
    opened = opening_pose(label.finger_pose)
    np.testing.assert_array_equal(opened[FLEXION], synthesis_poses.preshape()[FLEXION])
    spread = [finger_index(f, j, h) for f in range(4) for j in range(3) for h in (0, 1)]
    np.testing.assert_array_equal(opened[spread], label.finger_pose[spread])  # abduction kept
    standoff = synthesis_poses.thumb_standoff(label.finger_pose, label.finger_pose[finger_index(4, 0, 0)])
    np.testing.assert_array_equal(opened[THUMB], standoff[THUMB])


def test_pregrasp_qpos_interpolates_from_the_opening_pose(label):
    q = label.qpos
    np.testing.assert_allclose(pregrasp_qpos(q, np.zeros(3), 1.0), q, atol=1e-12)
    offset = np.array([0.01, -0.02, 0.03])
    start = pregrasp_qpos(q, offset, 0.25, rotvec=np.zeros(3))
    np.testing.assert_allclose(start[:3], q[:3] + offset)
    np.testing.assert_allclose(frames.rotation(frames.quat_from_euler_xyz(start[3:6])).as_matrix(),
                               frames.rotation(label.wrist_quat).as_matrix(), atol=1e-9)
    opened = opening_pose(q[6:])
    np.testing.assert_allclose(start[6:], opened + 0.25 * (q[6:] - opened))
    turned = pregrasp_qpos(q, offset, 0.25, rotvec=np.array([0.0, 0.0, 0.3]))
    angle = (frames.rotation(frames.quat_from_euler_xyz(turned[3:6])) * frames.rotation(label.wrist_quat).inv()).magnitude()
    assert angle == pytest.approx(0.3)


def test_sampled_starts_follow_the_reference_distribution(label):
    """The D-Grasp reference's qpos_reset figures (SPEC §1): wrist median 4.6 cm off (10-90%:
    2.1-7.3 cm), back along the approach (cos 0.88), +2.5 cm in z; fingers 78% of the way; wrist
    rotation median 0.32 rad."""
    rng = np.random.default_rng(0)
    q, quat = label.qpos, label.wrist_quat
    axis = approach_direction(quat)
    starts = np.array([sample_pregrasp(q, quat, rng, supported=False) for _ in range(4000)])
    offsets = starts[:, :3] - q[:3]
    dist = np.linalg.norm(offsets, axis=1)
    assert np.median(dist) == pytest.approx(0.046, abs=0.002)
    assert np.percentile(dist, 10) == pytest.approx(0.021, abs=0.002)
    assert np.percentile(dist, 90) == pytest.approx(0.073, abs=0.002)
    assert np.mean(offsets @ axis / dist) == pytest.approx(0.88, abs=0.03)
    turns = [(frames.rotation(frames.quat_from_euler_xyz(s[3:6])) * frames.rotation(quat).inv()).magnitude()
             for s in starts]
    assert np.median(turns) == pytest.approx(0.32, abs=0.01)
    opened = opening_pose(q[6:])
    moving = np.abs(q[6:] - opened) > 1e-3
    fraction = (starts[:, 6:][:, moving] - opened[moving]) / (q[6:][moving] - opened[moving])
    assert np.allclose(fraction, fraction[:, :1])  # one fraction per start, shared by all joints
    assert np.mean(fraction[:, 0]) == pytest.approx(0.78, abs=0.01)
    lifted = np.array([sample_pregrasp(q, quat, np.random.default_rng(i), supported=True)[2] for i in range(2000)])
    flat = np.array([sample_pregrasp(q, quat, np.random.default_rng(i), supported=False)[2] for i in range(2000)])
    assert np.mean(lifted - flat) == pytest.approx(np.mean(PregraspConfig().lift), abs=0.002)


def test_completed_references_start_clear_of_the_object_and_target_the_force_carrying_links():
    refs = [r.replace(start_qpos=None, quality={k: v for k, v in r.quality.items() if k != "force_targets"})
            for r in load_reference_set("ycb", "right", "train")[:3]]
    filled = complete_references(refs, seed=0)
    for ref, out in zip(refs, filled):
        assert out.allclose(ref.replace(start_qpos=out.start_qpos, target_contacts=out.target_contacts,
                                        quality=out.quality))
        ss = _scene_for(load_object(ref.object_name), "right", GeneratorConfig(table=ref.quality["table"] > 0))
        ss.scene.set_hand_qpos("right", out.start_qpos)
        assert ss.min_distance(ss.object_geoms, 0.05) >= 0.002
        assert 0.01 < np.linalg.norm(out.start_qpos[:3] - ref.qpos[:3]) < 0.2
        _, carrying = hold_test(ss.hold, "right", ref.qpos, (ref.object_pos, ref.object_quat), 1.0)
        carrying[15] = True
        np.testing.assert_array_equal(out.target_contacts, carrying)
        assert out.quality["force_targets"] == 1.0 and "hold_slip_mm" in out.quality
    again = complete_references(filled, seed=5)
    assert again[0].start_qpos is filled[0].start_qpos and again[0].target_contacts is filled[0].target_contacts
    np.testing.assert_array_equal(complete_references(refs, seed=0)[1].start_qpos, filled[1].start_qpos)
    moved = refs[0].replace(object_pos=refs[0].object_pos + 0.1)
    with pytest.raises(ValueError, match="not in the generator's frame"):
        complete_references([moved])


def test_unit_inertia_switch():
    from hoi_gym.envs.dgrasp import DGraspEnv

    refs = load_reference_set("ycb", "right", "train")[:1]
    real, unit = DGraspEnv(references=refs), DGraspEnv(references=refs, object_inertia="unit")
    body = real.object_body
    np.testing.assert_allclose(unit.model.body_inertia[body], np.ones(3))
    asset = load_object(refs[0].object_name)
    np.testing.assert_allclose(np.sort(real.model.body_inertia[body]), np.sort(np.linalg.eigvalsh(asset.inertia)),
                               rtol=1e-6)
    assert unit.model.body_mass[body] == real.model.body_mass[body] == pytest.approx(asset.mass)
    with pytest.raises(ValueError, match="object_inertia"):
        DGraspEnv(references=refs, object_inertia="identity")
