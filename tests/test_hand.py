"""The simulated human hand: structure, kinematics against the reference table, mirror, PD."""

import csv
from importlib import resources

import mujoco
import numpy as np
import pytest

from hoi_gym.hand import (
    HAND_DOF, add_hand, contact_link_names, fist_pose, joint_limits, joint_names, keypoint_names,
    keypoints_fk, mirror_qpos, open_pose, pose_from_qpos, qpos_from_pose,
)
from hoi_gym.sim.collision import HAND


def compiled(*sides, **kw):
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.timestep = 0.00222
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for side in sides:
        add_hand(spec, side, collision=HAND[side], **kw)
    return spec.compile()


def table_rows():
    text = resources.files("hoi_gym.hand").joinpath("assets").joinpath("hand_skeleton.tsv").read_text()
    return [r for r in csv.reader(text.splitlines(), delimiter="\t") if r and not r[0].startswith("#")]


def test_dof_and_names():
    model = compiled("right", "left")
    assert HAND_DOF == 51 and model.nq == 102 and model.nu == 102
    for side, p in (("right", "rh_"), ("left", "lh_")):
        names = joint_names(side)
        assert len(names) == 51 and len(set(names)) == 51 and all(n.startswith(p) for n in names)
        for n in names:
            model.joint(n)  # raises if absent
    assert joint_names()[:6] == ["rh_WRJ0x", "rh_WRJ0y", "rh_WRJ0z", "rh_WRJ0rx", "rh_WRJ0ry", "rh_WRJ0rz"]
    assert joint_names()[6:9] == ["rh_FFJ2_x", "rh_FFJ2_y", "rh_FFJ2_z"]
    assert joint_names()[-1] == "rh_THJ0_z"
    assert len(keypoint_names()) == 21 and keypoint_names()[0] == "wrist" and keypoint_names()[-1] == "THtip"
    links = contact_link_names()
    assert len(links) == 16 and links[0] == "palm" and links[15] == "thdistal"


def test_joint_types_limits_and_actuators_follow_the_table():
    model = compiled("right")
    rows = [r for r in table_rows() if r[1] != "fixed"]
    assert len(rows) == 51
    lim = joint_limits("right")
    for i, (name, row) in enumerate(zip(joint_names(), rows)):
        j = model.joint(name)
        assert j.type[0] == (mujoco.mjtJoint.mjJNT_SLIDE if row[1] == "prismatic" else mujoco.mjtJoint.mjJNT_HINGE)
        expected = [-np.pi, np.pi] if 3 <= i < 6 else [float(row[4]), float(row[5])]  # +-3.14 = a full turn
        np.testing.assert_allclose(j.range, expected)
        np.testing.assert_allclose(lim[i], j.range)
        a = model.actuator("rh_A_" + name[3:])
        assert a.trnid[0] == j.id
        assert a.gainprm[0] == 50.0 and a.biasprm[1] == -50.0
        assert a.biasprm[2] == (-0.1 if i < 3 else -0.2)
        np.testing.assert_allclose(a.ctrlrange, j.range)
        assert model.dof_damping[j.dofadr[0]] == (10.0 if i < 3 else 1.0)


def test_zero_pose_keypoints_equal_the_skeleton_table():
    """At q = 0 every keypoint is the sum of the table offsets along its chain."""
    expected, current = {"wrist": np.zeros(3)}, np.zeros(3)
    for name, kind, offset, *_ in table_rows()[6:]:
        off = np.array([float(v) for v in offset.split()])
        finger = name[:2]
        if name.endswith("Tip"):
            expected[finger + "tip"] = current + off
            current = None
            continue
        if current is None or name[2:4] == "J2" and len(name) == 4:
            current = np.zeros(3)
        current = current + off
        if kind == "revolute" and len(name) == 4:
            expected[name] = current
    np.testing.assert_allclose(keypoints_fk("right", np.zeros(51)),
                               np.array([expected[k] for k in keypoint_names()]), atol=1e-9)


def test_bone_lengths_are_preserved_in_any_pose():
    rng = np.random.default_rng(1)
    lim = joint_limits()
    zero = keypoints_fk("right", np.zeros(51))
    chains = [[0, 1 + 3 * f, 2 + 3 * f, 3 + 3 * f, 16 + f] for f in range(5)]
    for _ in range(5):
        q = rng.uniform(lim[:, 0], lim[:, 1])
        q[:3] = rng.uniform(-0.5, 0.5, 3)
        kp = keypoints_fk("right", q)
        for c in chains:
            np.testing.assert_allclose(np.linalg.norm(np.diff(kp[c[1:]], axis=0), axis=1),
                                       np.linalg.norm(np.diff(zero[c[1:]], axis=0), axis=1), atol=1e-9)


def test_left_hand_is_the_mirror_image_of_the_right():
    rng = np.random.default_rng(0)
    lim = joint_limits()
    for _ in range(5):
        q = np.zeros(51)
        q[6:] = rng.uniform(lim[6:, 0], lim[6:, 1])
        right, left = keypoints_fk("right", q), keypoints_fk("left", q)
        np.testing.assert_allclose(left, right * np.array([1.0, 1.0, -1.0]), atol=1e-9)
    assert not np.allclose(left, right)
    # the whole hand, wrist included, mirrors across the world x-y plane with mirror_qpos
    q = rng.uniform(lim[:, 0], lim[:, 1])
    np.testing.assert_allclose(keypoints_fk("left", mirror_qpos(q)), keypoints_fk("right", q) * [1.0, 1.0, -1.0],
                               atol=1e-9)


def test_mass_inertia_and_geom_groups():
    model = compiled("right")
    assert model.body_subtreemass[model.body("rh_palm").id] == pytest.approx(0.335, abs=0.002)
    for link in contact_link_names():
        assert np.all(model.body_inertia[model.body("rh_" + link).id] > 0)
    collision = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    visual = [g for g in range(model.ngeom) if g not in collision]
    assert len(collision) == 17  # palm box + palm capsule + 15 phalanx capsules
    assert all(model.geom_group[g] == 3 for g in collision)
    assert all(model.geom_group[g] == 2 and model.geom_rgba[g][3] == 1 for g in visual) and len(visual) == 16
    radii = sorted({round(model.geom_size[g][0], 4) for g in collision if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE})
    assert radii == [0.0065, 0.0075, 0.009, 0.01, 0.015]


def test_pose_conversion_round_trip():
    rng = np.random.default_rng(2)
    q = rng.uniform(-1.0, 1.0, 51)
    pos, quat, fingers = pose_from_qpos(q)
    assert quat.shape == (4,) and np.isclose(np.linalg.norm(quat), 1.0)
    np.testing.assert_allclose(qpos_from_pose(pos, quat, fingers), q, atol=1e-10)
    # the wrist quaternion is the palm's world orientation in MuJoCo
    model = compiled("right")
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    xq = data.xquat[model.body("rh_palm").id]
    assert abs(abs(np.dot(xq, quat)) - 1.0) < 1e-10
    with pytest.raises(ValueError, match="shape"):
        pose_from_qpos(np.zeros(50))


@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("pose", [open_pose, fist_pose], ids=["open", "fist"])
def test_pd_holds_pose_under_gravity(side, pose):
    model = compiled(side)
    data = mujoco.MjData(model)
    q = np.zeros(51)
    q[:3] = (0.1, -0.2, 0.6)
    q[3:6] = (0.3, -0.4, 1.0)
    q[6:] = pose()
    data.qpos[:] = q
    data.ctrl[:] = q
    for _ in range(int(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert np.abs(data.qpos[6:] - q[6:]).max() < 0.02
    assert np.abs(data.qpos[:3] - q[:3]).max() < 1e-3  # wrist held in place


def test_random_pd_targets_for_10_s_stay_finite():
    model = compiled("right")
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    lim = joint_limits()
    for _ in range(int(10.0 / (13 * model.opt.timestep))):
        target = rng.uniform(lim[:, 0], lim[:, 1])
        target[:3] = rng.uniform(-0.3, 0.3, 3)
        data.ctrl[:] = target
        for _ in range(13):
            mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert np.all(data.qpos[6:] >= lim[6:, 0] - 0.05) and np.all(data.qpos[6:] <= lim[6:, 1] + 0.05)


def test_adding_a_hand_twice_or_with_degrees_is_an_error():
    spec = mujoco.MjSpec()
    with pytest.raises(ValueError, match="degree"):
        add_hand(spec, "right", collision=HAND["right"])
    spec.compiler.degree = False
    add_hand(spec, "right", collision=HAND["right"])
    with pytest.raises(ValueError, match="already"):
        add_hand(spec, "right", collision=HAND["right"])
    with pytest.raises(ValueError, match="side"):
        add_hand(spec, "middle", collision=(0, 0))
