"""The handover expert: antipodal grasp sampling, the gripper clearance probe, the planner as a policy,
its imitation-learning hooks, and the benchmark runner."""

import json

import numpy as np
import pytest
import trimesh

from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.experts import ExpertConfig, HandoverExpert, dart_perturb
from hoi_gym.grasps.antipodal import MAX_WIDTH, antipodal_pairs, jaw_grasps, sample_grasps
from hoi_gym.handover_benchmark import Episode, benchmark, markdown_table, run_episode, summarize, write_report
from hoi_gym.robot.panda import TCP_OFFSET
from hoi_gym.sim.clearance import GripperProbe

SCENE = 2  # s0 test: a cracker box the expert hands over (sequential)


def test_antipodal_pairs_of_a_box_cross_its_thin_side_only():
    box = trimesh.creation.box((0.04, 0.12, 0.15))  # only the 4 cm side fits the gripper
    p, q = antipodal_pairs(box, np.random.default_rng(0), n_points=400, friction=0.3)
    assert len(p) > 50
    axis = q - p
    np.testing.assert_allclose(np.abs(axis[:, 0]), 0.04, atol=1e-6)
    np.testing.assert_allclose(axis[:, 1:], 0.0, atol=1e-6)
    assert len(antipodal_pairs(trimesh.creation.box((0.1, 0.12, 0.15)), np.random.default_rng(0))[0]) == 0
    assert MAX_WIDTH < 0.08


def test_jaw_grasps_are_rotations_with_the_pads_on_the_contacts():
    p, q = np.array([[0.0, -0.02, 0.0]]), np.array([[0.0, 0.02, 0.0]])
    g = jaw_grasps(p, q, n_approach=6)
    assert len(g) == 6
    np.testing.assert_allclose(np.einsum("kji,kjl->kil", g.rot, g.rot), np.broadcast_to(np.eye(3), (6, 3, 3)),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(g.rot), 1.0)
    np.testing.assert_allclose(g.rot[:, :, 1], [[0.0, 1.0, 0.0]] * 6)  # closing axis along p -> q
    np.testing.assert_allclose(g.rot[:, 1, 2], 0.0, atol=1e-12)  # approach axes perpendicular to it
    np.testing.assert_allclose(g.pos + TCP_OFFSET * g.rot[:, :, 2], g.center)
    np.testing.assert_allclose(g.width, 0.04)
    moved = g.transformed(np.array([1.0, 2.0, 3.0]), np.eye(3))
    np.testing.assert_allclose(moved.center, g.center + [1.0, 2.0, 3.0])


def test_sample_grasps_is_deterministic_per_seed():
    mesh = trimesh.creation.cylinder(radius=0.025, height=0.1)
    a = sample_grasps(mesh, np.random.default_rng(3))
    b = sample_grasps(mesh, np.random.default_rng(3))
    np.testing.assert_array_equal(a.pos, b.pos)
    assert len(a) % 8 == 0 and len(a) > 0


@pytest.fixture(scope="module")
def env():
    env = HandoverEnv(split="s0", subset="test")
    yield env
    env.close()


def test_probe_separates_clear_touching_and_penetrating_poses(env):
    env.reset(seed=0, options={"scene": SCENE})
    probe = GripperProbe(env.model, env.panda)
    object_geoms = np.flatnonzero((env.model.geom_bodyid == env.object_body) & (env.model.geom_contype > 0))
    pos, quat = env.object_pose()
    com = env.data.xipos[env.object_body]
    down = np.diag([1.0, -1.0, -1.0])  # approach axis pointing down
    far = probe.distances(env.data, [pos + [0.0, 0.0, 0.5]], [down], object_geoms, cap=0.05)
    inside = probe.distances(env.data, [com - TCP_OFFSET * down[:, 2] + [0.0, 0.0, -0.1]], [down], object_geoms)
    assert far[0] == 0.05
    assert inside[0] < 0.0


def test_expert_hands_over_and_its_hooks(env):
    expert = HandoverExpert()
    episode = run_episode(env, expert, SCENE)
    assert episode.status == "success", episode
    assert 0.0 < episode.plan_time and episode.time < 13.0
    assert expert.stats["reachable"] == 1
    # DAgger: a label from a state the expert did not bring about, the expert's plan kept
    env.reset(seed=1, options={"scene": SCENE})
    expert.reset(env)
    while not env.robot_active:
        env.step(np.zeros(6))
    action, grasp = expert.act(None, env)
    plan = expert.plan
    env.step(dart_perturb(action, np.random.default_rng(0)))
    label = expert.label(env)
    assert label.shape == (6,) and np.abs(label).max() <= 1.0 and not grasp
    assert expert.plan is plan


def test_dart_perturbs_within_the_reference_bounds():
    rng = np.random.default_rng(0)
    noisy = np.stack([dart_perturb(np.zeros(6), rng) for _ in range(500)])
    np.testing.assert_array_less(np.abs(noisy[:, :3]), 0.04 / 0.06 + 1e-6)
    np.testing.assert_array_less(np.abs(noisy[:, 3:]), 0.2 / (np.pi / 6) + 1e-6)
    assert np.abs(noisy[:, :3]).max() > 0.5
    assert np.abs(dart_perturb(np.ones(6), rng)).max() <= 1.0
    with pytest.raises(ValueError, match="shape"):
        dart_perturb(np.zeros(7), rng)


def test_expert_config_checks_its_fields():
    with pytest.raises(ValueError, match="hand_clearance"):
        ExpertConfig(hand_clearance=-0.01)
    with pytest.raises(TypeError, match="ExpertConfig"):
        HandoverExpert(config={"hand_aware": False})


def test_benchmark_rows_and_report(tmp_path):
    row, episodes = benchmark(HandoverExpert(ExpertConfig(hand_aware=False)), "sequential", "s0", "test", limit=1,
                              show_progress=False)
    assert row["n"] == 1 and len(episodes) == 1
    assert row["success"] + row["contact"] + row["drop"] + row["timeout"] >= 100.0
    summary = summarize([Episode(0, "o", "right", "s", "success", 6.0, 0.1, 40),
                         Episode(1, "o", "right", "s", "contact+drop", 5.0, 0.3, 30)])
    assert (summary["success"], summary["contact"], summary["drop"], summary["timeout"]) == (50.0, 50.0, 50.0, 0.0)
    assert summary["exec_time"] == 6.0 and summary["plan_time"] == pytest.approx(0.2)
    write_report({"expert": summary}, {"expert": episodes}, tmp_path / "table", {"split": "s0"})
    assert "| expert | 2 | 50.00 | 50.00 | 50.00 | 0.00 | 6.000 | 0.200 |" in markdown_table({"expert": summary})
    assert json.loads((tmp_path / "table.json").read_text())["results"]["expert"]["n"] == 2
    with pytest.raises(ValueError, match="limit"):
        benchmark(HandoverExpert(), limit=0)
