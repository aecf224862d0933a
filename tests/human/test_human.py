"""Synthetic handover scenes: the scene format and its checks, the motion, subjects, splits."""

from __future__ import annotations

import numpy as np
import pytest

from hoi_gym import frames
from hoi_gym.human import HandoverScene, expand, load_scene, make_subjects, minimum_jerk, save_scene
from hoi_gym.human.sets import SPLIT_KINDS, load_plans, save_plans, split
from hoi_gym.objects import load_object
from hoi_gym.robot.layout import TABLE_TOP_Z
from hoi_gym.synthesis.handover import plan_handover


@pytest.fixture(scope="module")
def plans():
    """Two handovers of a mug, by a right- and a left-handed subject."""
    mug = load_object("ycb/025_mug")
    subjects = make_subjects(2, seed=3)
    out = [plan_handover(mug, s, np.random.default_rng(k)) for k, s in enumerate(subjects)]
    assert all(p is not None for p in out)
    return out


def test_minimum_jerk_profile():
    s = np.linspace(0, 1, 101)
    y = minimum_jerk(s)
    assert y[0] == 0 and y[-1] == 1 and np.all(np.diff(y) >= 0)
    assert minimum_jerk(np.array([0.5]))[0] == pytest.approx(0.5)
    velocity = np.gradient(y, s)
    assert velocity[0] == pytest.approx(0, abs=1e-3) and velocity[-1] == pytest.approx(0, abs=1e-3)


def test_a_handover_reaches_grasps_carries_and_holds(plans):
    for plan in plans:
        scene = expand(plan)
        assert scene.side == plan.side and scene.dt == pytest.approx(1 / 30)
        stop = int(round(scene.stop_time / scene.dt))
        np.testing.assert_allclose(scene.qpos[0], plan.rest_qpos)
        # the object rests on the table until the hand has closed, then moves rigidly with the hand
        grasped = sum(max(int(round(d * 30)), 1) for d in (plan.rest, plan.reach, plan.close))  # frame index
        np.testing.assert_allclose(scene.object_pos[:grasped + 1], np.repeat(plan.object_pos[None], grasped + 1, 0))
        assert plan.object_pos[2] == TABLE_TOP_Z
        np.testing.assert_allclose(scene.qpos[grasped], plan.grasp_qpos, atol=1e-9)
        rel = np.array([frames.to_local(scene.qpos[i, :3], scene.object_pos[i], scene.object_quat[i])
                        for i in range(grasped, scene.steps)])
        assert np.ptp(rel, axis=0).max() < 1e-9
        # it ends at the handover pose and holds still after stop_time, hand on the human's side
        np.testing.assert_allclose(scene.object_pos[stop], plan.handover_pos, atol=1e-9)
        assert frames.geodesic_angle(scene.object_quat[-1], plan.handover_quat) < 1e-6
        assert np.ptp(scene.qpos[stop:], axis=0).max() < 1e-9 and scene.steps > stop + 1
        assert scene.qpos[-1, 1] > scene.object_pos[-1, 1]
        # smooth: the wrist below 1.5 m/s (a human reach peaks near 1 m/s), joints below 3 rad/s
        step = np.abs(np.diff(scene.qpos, axis=0))
        assert step[:, :3].max() < 0.05 and step[:, 3:].max() < 0.1


def test_scene_file_round_trip_and_interpolation(plans, tmp_path):
    scene = expand(plans[0])
    save_scene(tmp_path / "s.npz", scene)
    back = load_scene(tmp_path / "s.npz")
    assert (back.side, back.object_name, back.subject, back.stop_time) == (scene.side, scene.object_name, scene.subject, scene.stop_time)
    np.testing.assert_allclose(back.qpos, scene.qpos, atol=1e-5)  # stored as float32
    q, pos, quat = scene.frame(1.5 * scene.dt)
    np.testing.assert_allclose(q, (scene.qpos[1] + scene.qpos[2]) / 2)
    np.testing.assert_allclose(scene.frame(-1.0)[1], scene.object_pos[0])
    np.testing.assert_allclose(scene.frame(1e3)[0], scene.qpos[-1])
    times = np.array([-1.0, 0.0, 0.37 * scene.dt, 2.5 * scene.dt, scene.duration, 1e3])
    for k, arrays in enumerate(zip(*scene.frames(times))):  # the vectorized frames are frame's
        for a, b in zip(arrays, scene.frame(times[k])):
            np.testing.assert_allclose(a, b, atol=1e-12)
    flipped = HandoverScene(scene.side, scene.object_name, scene.subject, scene.dt, scene.qpos[:2], scene.object_pos[:2],
                            np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0]]), 0.0)  # the same rotation, signs flipped
    np.testing.assert_allclose(np.abs(flipped.frame(0.5 * scene.dt)[2]), [1.0, 0, 0, 0])  # the shorter arc


def test_bad_scenes_fail_with_the_field_named(plans, tmp_path):
    good = expand(plans[0])
    fields = dict(side=good.side, object_name=good.object_name, subject=good.subject, dt=good.dt, qpos=good.qpos,
                  object_pos=good.object_pos, object_quat=good.object_quat, stop_time=good.stop_time)
    nan = good.qpos.copy()
    nan[5, 7] = np.nan
    cases = {"qpos": dict(qpos=nan), "shape": dict(qpos=good.qpos[:, :50]), "object_quat": dict(object_quat=good.object_quat * 2),
             "unknown object": dict(object_name="ycb/999_nothing"), "side": dict(side="middle"),
             "stop_time": dict(stop_time=1e3), "object_pos": dict(object_pos=good.object_pos[:-1])}
    for match, change in cases.items():
        with pytest.raises(ValueError, match=match if match != "shape" else "qpos: expected shape"):
            HandoverScene(**{**fields, **change})
    (tmp_path / "bad.npz").write_bytes(b"not an npz")
    with pytest.raises(ValueError, match="not a handover scene file"):
        load_scene(tmp_path / "bad.npz")
    with pytest.raises(FileNotFoundError):
        load_scene(tmp_path / "missing.npz")


def test_plans_round_trip_to_the_same_scenes(plans, tmp_path):
    save_plans(tmp_path / "p.npz", plans)
    for a, b in zip(plans, load_plans(tmp_path / "p.npz")):
        sa, sb = expand(a), expand(b)
        assert np.array_equal(sa.qpos, sb.qpos) and np.array_equal(sa.object_quat, sb.object_quat)
        assert a.meta == b.meta


def test_subjects_are_seeded_and_alternate_hands():
    a, b = make_subjects(6, seed=1), make_subjects(6, seed=1)
    assert a == b and [s.side for s in a] == ["right", "left"] * 3
    assert make_subjects(6, seed=2) != a
    with pytest.raises(ValueError):
        make_subjects(0)


class _Row:
    def __init__(self, side, subject, object_name):
        self.side, self.subject, self.object_name = side, subject, object_name


def test_splits_hold_out_what_they_name():
    rows = [_Row(side, f"sub{s}", f"obj{o}") for s in range(10) for o in range(9) for side in ("right", "left")
            if (s % 2 == 0) == (side == "right")]
    for kind in SPLIT_KINDS:
        parts = split(rows, kind, seed=0)
        assert sorted(i for p in parts.values() for i in p) == list(range(len(rows)))  # a partition
        attr = {"s1": "subject", "s2": "side", "s3": "object_name"}.get(kind)
        if attr:
            train = {getattr(rows[i], attr) for i in parts["train"]}
            assert not train & {getattr(rows[i], attr) for i in parts["test"] + parts["val"]}
    assert {rows[i].side for i in split(rows, "s2")["test"]} == {"left"}
    assert len(split(rows, "s1")["train"]) == 7 * 9 and len(split(rows, "s3")["test"]) == 10
    with pytest.raises(ValueError, match="split kind"):
        split(rows, "s4")


def test_the_bundled_set_expands_with_every_split():
    from hoi_gym.human.sets import load_handover_set, load_plans, handover_set_file

    plans = load_plans(handover_set_file("ycb"))
    assert len(plans) >= 200 and len({p.object_name for p in plans}) == 21 and {p.side for p in plans} == {"right", "left"}
    for kind in SPLIT_KINDS:
        sizes = {subset: len(idx) for subset, idx in split(plans, kind).items()}
        assert sum(sizes.values()) == len(plans) and min(sizes.values()) > 0, (kind, sizes)
    scenes = load_handover_set("ycb", "s0", "test")
    assert scenes and all(s.stop_time < s.duration for s in scenes)
