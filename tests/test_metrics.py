"""D-Grasp metrics (hoi_gym.metrics) on constructed trajectories and meshes."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from hoi_gym import frames, metrics

DT = 0.03
STEPS_5S = 167  # ceil(5 / 0.03): the window covers at least 5 s


def drift(speed: float, n: int = STEPS_5S + 1) -> np.ndarray:
    """(n, 3) object positions in the wrist frame drifting along x at ``speed`` m/s."""
    return np.outer(np.arange(n) * DT * speed, [1.0, 0.0, 0.0]) + [0.0, -0.05, 0.02]


def box(extents, center=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(center))


# --------------------------------------------------------------------------- success / SimDist

def test_held_object_succeeds_and_simdist_is_the_drift_speed():
    p = drift(0.005)  # 5 mm/s slow creep, 2.5 cm in 5 s: still held
    assert metrics.failure_step(p) is None
    assert metrics.success(p, DT)
    assert np.isclose(metrics.sim_dist(p, DT), 5.0)


def test_slip_within_the_window_fails():
    p = drift(0.002)
    p[60:] += [0.0, 0.0, -0.08]  # falls out of the hand at 1.8 s
    assert metrics.failure_step(p) == 60
    assert not metrics.success(p, DT)
    assert np.isclose(metrics.sim_dist(p, DT), 2.0)  # only the steps before the fall count
    late = drift(0.002, n=250)
    late[200:] += [0.0, 0.0, -0.08]  # after the 5 s window
    assert metrics.success(late, DT)
    assert np.isclose(metrics.sim_dist(late, DT), 2.0)


def test_height_drop_counts_as_a_fall():
    p = drift(0.0)
    height = np.full(len(p), 0.8)
    height[100:] = 0.65  # hand and object sink together 15 cm
    assert metrics.success(p, DT)
    assert metrics.failure_step(p, height) == 100
    assert not metrics.success(p, DT, object_height=height)
    assert metrics.success(p, DT, object_height=height, drop=0.2)


def test_stability_metrics_check_inputs():
    with pytest.raises(ValueError, match="window"):
        metrics.success(drift(0.0, n=50), DT)
    with pytest.raises(ValueError, match=r"\(T, 3\)"):
        metrics.sim_dist(np.zeros((10, 2)), DT)
    with pytest.raises(ValueError, match="object_height"):
        metrics.failure_step(drift(0.0), np.zeros(3))


def test_contact_ratio():
    target = np.isin(np.arange(16), [0, 3, 6, 15])
    achieved = np.zeros((2, 16), bool)
    achieved[0, [0, 3, 9]] = True  # 2 of 4 targets (link 9 is no target)
    achieved[1, [0, 3, 6, 15]] = True
    assert metrics.contact_ratio(achieved, target) == 0.75
    assert np.isnan(metrics.contact_ratio(achieved, np.zeros(16, bool)))
    with pytest.raises(ValueError):
        metrics.contact_ratio(achieved[:, :15], target)


def test_mpe_and_geodesic():
    assert metrics.mpe([0.3, 0.4, 1.0], [0.0, 0.0, 1.0]) == pytest.approx(0.5)
    identity = np.array([1.0, 0, 0, 0])
    assert metrics.geodesic(frames.quat_of(Rotation.from_rotvec([0, 0.7, 0])), identity) == pytest.approx(0.7)
    assert metrics.geodesic(np.array([0.0, 1, 0, 0]), identity) == pytest.approx(np.pi)


# ---------------------------------------------------------------------------- interpenetration

def test_overlapping_boxes_give_the_overlap_volume():
    hand = box([0.04, 0.04, 0.04])
    obj = box([0.04, 0.04, 0.04], center=[0.0213, 0.0071, 0.0])
    expected = (0.04 - 0.0213) * (0.04 - 0.0071) * 0.04 * 1e6  # 24.6 cm³
    assert metrics.interpenetration_volume([hand], obj) == pytest.approx(expected, rel=0.05)


def test_cube_inside_a_bigger_cube_and_union_of_hand_parts():
    hand = box([0.02, 0.02, 0.02], center=[0.005, 0.0, 0.0])
    obj = box([0.05, 0.05, 0.05])
    assert metrics.interpenetration_volume([hand], obj) == pytest.approx(8.0, rel=0.05)
    assert metrics.interpenetration_volume([hand, hand.copy()], obj) == pytest.approx(8.0, rel=0.05)
    assert metrics.interpenetration_volume([box([0.02] * 3, center=[0.1, 0, 0])], obj) == 0.0
    assert metrics.interpenetration_volume([], obj) == 0.0
    open_mesh = obj.copy()
    open_mesh.update_faces(np.arange(len(open_mesh.faces)) > 0)
    with pytest.raises(ValueError, match="watertight"):
        metrics.interpenetration_volume([hand], open_mesh)


def test_hand_collision_meshes_from_geom_arrays():
    turn = Rotation.from_euler("y", np.pi / 2).as_matrix()  # local z -> world x
    kinds = [mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CAPSULE]
    sizes = [[0.01, 0.02, 0.03], [0.01, 0.02, 0.0]]
    pos = [[0.1, 0.0, 0.0], [0.0, 0.0, 0.5]]
    mats = [np.eye(3).ravel(), turn.ravel()]
    box_mesh, capsule = metrics.hand_collision_meshes(kinds, sizes, pos, mats)
    np.testing.assert_allclose(box_mesh.bounds, [[0.09, -0.02, -0.03], [0.11, 0.02, 0.03]], atol=1e-12)
    np.testing.assert_allclose(capsule.bounds, [[-0.03, -0.01, 0.49], [0.03, 0.01, 0.51]], atol=1e-9)
    assert capsule.volume == pytest.approx(np.pi * 0.01 ** 2 * 0.04 + 4 / 3 * np.pi * 0.01 ** 3, rel=0.01)
    with pytest.raises(ValueError, match="capsule"):
        metrics.hand_collision_meshes([mujoco.mjtGeom.mjGEOM_SPHERE], [[0.01, 0, 0]], [[0, 0, 0]],
                                      [np.eye(3).ravel()])
    with pytest.raises(ValueError, match="geom arrays"):
        metrics.hand_collision_meshes(kinds, sizes[:1], pos, mats)


def test_window_steps_cover_at_least_the_window():
    from hoi_gym.metrics import window_steps

    assert window_steps(0.5, 5.0) == 10  # exact multiple: no extra step
    assert window_steps(0.00222 * 13, 5.0) == 174  # the D-Grasp control step: 174 x 28.86 ms >= 5 s
    assert 174 * 0.00222 * 13 >= 5.0 > 173 * 0.00222 * 13
    with pytest.raises(ValueError):
        window_steps(0.0, 5.0)
