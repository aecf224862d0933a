"""Frame helpers agree with MuJoCo's own quaternion functions."""

import warnings

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym import frames


def test_euler_xyz_matches_mujoco_nested_hinges():
    rng = np.random.default_rng(0)
    for _ in range(10):
        euler = rng.uniform(-np.pi, np.pi, 3)
        expected = np.zeros(4)
        mujoco.mju_euler2Quat(expected, euler, "xyz")  # MuJoCo: lower case = moving (intrinsic) axes
        q = frames.quat_from_euler_xyz(euler)
        assert abs(abs(q @ expected) - 1.0) < 1e-12
        np.testing.assert_allclose(frames.quat_from_euler_xyz(frames.euler_xyz_from_quat(q)), q, atol=1e-12)


def test_rpy_is_fixed_axis_xyz():
    rpy = np.array([0.3, -0.2, 1.1])
    expected = np.zeros(4)
    mujoco.mju_euler2Quat(expected, rpy, "XYZ")  # MuJoCo: upper case = fixed axes
    assert abs(abs(frames.quat_from_rpy(rpy) @ expected) - 1.0) < 1e-12


def test_local_world_round_trip_and_geodesic():
    rng = np.random.default_rng(1)
    pos, quat = rng.normal(size=3), frames.quat_from_euler_xyz(rng.uniform(-1, 1, 3))
    pts = rng.normal(size=(21, 3))
    np.testing.assert_allclose(frames.to_world(frames.to_local(pts, pos, quat), pos, quat), pts, atol=1e-12)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    np.testing.assert_allclose(frames.to_world(pts, pos, quat), pts @ mat.reshape(3, 3).T + pos, atol=1e-12)
    turn = frames.quat_from_euler_xyz([0.0, 0.0, 0.7])
    assert np.isclose(frames.geodesic_angle(np.array([1.0, 0, 0, 0]), turn), 0.7)
    assert frames.quat_of(frames.rotation(-quat))[0] >= 0


def test_euler_and_relative_quaternion_give_scipy_and_mujoco_values():
    """The per-step float versions: the values scipy's as_euler("XYZ") and mju_mulQuat give."""
    rng = np.random.default_rng(2)
    gimbal = [frames.quat_from_euler_xyz([0.3, s * np.pi / 2, -0.2]) for s in (1, -1)]  # middle angle ±pi/2
    for q in [*rng.normal(size=(200, 4)), *gimbal]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy warns of the gimbal lock
            expected = Rotation.from_quat(q[[1, 2, 3, 0]]).as_euler("XYZ")
        np.testing.assert_array_equal(frames.euler_xyz_from_quat(q), expected)
    for a, b in rng.normal(size=(200, 2, 4)):
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        conj, expected = np.zeros(4), np.zeros(4)
        mujoco.mju_negQuat(conj, a)
        mujoco.mju_mulQuat(expected, conj, b)
        # to the last bit: mujoco 4.1's mju_mulQuat and the numpy product round differently (1 ulp seen)
        np.testing.assert_allclose(frames.relative_quat(a, b), expected, rtol=0, atol=4e-16)
        np.testing.assert_allclose(frames.relative_euler_xyz(a, b), frames.euler_xyz_from_quat(expected),
                                   rtol=0, atol=1e-14)
    pts, pos, quat = rng.normal(size=(5, 3)), rng.normal(size=3), frames.quat_from_euler_xyz([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(frames.to_world(pts, pos, quat), frames.to_world(pts, pos, frames.matrix(quat)))
