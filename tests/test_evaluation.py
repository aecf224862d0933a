"""The D-Grasp evaluation runner: episodes, interpenetration, summaries and tables."""

import json

import numpy as np
import pytest

from hoi_gym import approach_close
from hoi_gym.envs import DGraspEnv, DGraspMotionEnv
from hoi_gym.evaluation import (ApproachClosePolicy, evaluate, evaluate_motion, hand_interpenetration, label_tracking_policy,
                                run_episode, scripted_holds,
                                markdown_motion_table, markdown_table, summarize, write_results, zero_policy)
import pinned
from hoi_gym.grasps import load_reference_set
from hoi_gym.synthesis import GeneratorConfig, generate
from hoi_gym.objects import from_mesh
from hoi_gym.objects.unseen import write_unseen_meshes


def test_summarize_and_table_on_constructed_episodes(tmp_path):
    episodes = [
        {"success": 1.0, "sim_dist": 2.0, "interpenetration_cm3": 1.0, "contact_ratio": 0.5, "mpe": 0.1,
         "geodesic": 0.2, "sim_unstable": False},
        {"success": 0.0, "sim_dist": 4.0, "interpenetration_cm3": 3.0, "contact_ratio": 0.25, "mpe": 0.3,
         "geodesic": 0.4, "sim_unstable": False},
        {"success": 0.0, "sim_dist": float("nan"), "interpenetration_cm3": 2.0, "contact_ratio": float("nan"),
         "mpe": float("nan"), "geodesic": float("nan"), "sim_unstable": True},
    ]
    s = summarize(episodes)
    assert s["success"] == pytest.approx(1 / 3) and s["unstable"] == 1
    assert s["sim_dist_mean"] == 3.0 and s["sim_dist_std"] == 1.0
    assert s["interpenetration_cm3"] == 2.0 and s["contact_ratio"] == 0.375
    rows = {"Label+PD": {"train": s, "test": s}}
    table = markdown_table(rows)
    assert table.splitlines()[0].startswith("| Method | train: Success")
    assert "| Label+PD | 0.33 | 3.0 ± 1.0 | 2.00 |" in table
    write_results(rows, tmp_path / "t", {"side": "right"})
    assert json.loads((tmp_path / "t.json").read_text())["results"]["Label+PD"]["train"]["episodes"] == 3
    assert (tmp_path / "t.md").read_text() == table
    assert s["mpe"] == pytest.approx(0.2) and s["geodesic"] == pytest.approx(0.3)
    motion = {"Ours": {"easy": s, "hard": s}}
    assert "| Ours | 0.33 | 0.200 | 0.300 | 0.33 | 0.200 | 0.300 |" in markdown_motion_table(motion)
    write_results(rows, tmp_path / "m", {}, motion)
    text = (tmp_path / "m.md").read_text()
    assert text.startswith(table) and "easy: MPE [m]" in text
    assert json.loads((tmp_path / "m.json").read_text())["motion"]["Ours"]["hard"]["episodes"] == 3


def test_label_pd_episodes_run_the_protocol():
    refs = load_reference_set("ycb", "right", "test")[:2]
    episodes = evaluate(zero_policy, refs, from_label=True)
    assert [e["object"] for e in episodes] == [r.object_name for r in refs]
    for e in episodes:
        assert e["success"] in (0.0, 1.0)
        assert e["sim_unstable"] or (np.isfinite(e["sim_dist"]) and e["sim_dist"] >= 0)
        assert 0.0 <= e["interpenetration_cm3"] < 5.0


def test_interpenetration_of_a_hand_pushed_into_the_object():
    env = DGraspMotionEnv()
    ref = env.references[0]
    env.reset(seed=0, options={"reference": ref, "start_qpos": ref.qpos})
    touching = hand_interpenetration(env)
    q = ref.qpos.copy()
    centre = ref.object_pos + [0.0, 0.0, env.asset.height / 2]
    q[:3] += 0.5 * (centre - env.data.xpos[env.hand.palm_body])  # halfway into the object
    env.scene.set_hand_qpos("right", q)
    assert hand_interpenetration(env) > touching + 1.0
    q[2] += 1.0
    env.scene.set_hand_qpos("right", q)
    assert hand_interpenetration(env) == 0.0


def test_motion_episodes_report_goal_errors():
    refs = load_reference_set("ycb", "right", "test")[:1]
    episodes = evaluate_motion(zero_policy, refs, "hard", goals=2, seed=3)
    assert len(episodes) == 2
    for e in episodes:
        assert e["sim_unstable"] or (0.0 <= e["mpe"] < 2.0 and 0.0 <= e["geodesic"] <= np.pi)
    assert episodes[0]["mpe"] != episodes[1]["mpe"]  # two different random goals


def test_label_pd_holds_far_more_grasps_with_finger_armature():
    """Label+PD on 42 bundled references spread over the objects: with the hand's finger armature
    about a third hold; with it removed, contact friction spins the near-massless phalanges and
    most of those slip out (measured 15 against 5), so the test can fail."""
    import mujoco

    refs = load_reference_set("ycb", "right", "train")[::10]
    held = {}
    for finger_armature in (None, 0.0):
        env = DGraspMotionEnv(side="right", references=list(refs), grasp_steps=1)
        held[finger_armature] = 0
        for i, ref in enumerate(refs):
            options = {"reference": ref, "goal": (ref.object_pos, ref.object_quat), "start_qpos": ref.qpos,
                       "hold_pose": ref.qpos}
            env.reset(seed=i, options=options)
            if finger_armature is not None:
                env.model.dof_armature[env.hand.dof[6:]] = finger_armature
                mujoco.mj_setConst(env.model, env.data)
                env.reset(seed=i, options=options)
            while True:
                *_, terminated, truncated, info = env.step(np.zeros(51, np.float32))
                if terminated or truncated:
                    break
            held[finger_armature] += info["success"] == 1.0
        env.close()
    assert held[None] >= 10 and held[0.0] <= held[None] / 2, held


def test_label_tracking_policy_drives_the_hand_to_the_label():
    """Its residuals head straight for the label's wrist rotation and finger angles, capped by the
    env's action bound: with a wide bound the hand is at the label well within the grasp phase."""
    ref = load_reference_set("ycb", "right", "train")[3]
    errors = {}
    for bound in (1.0, 100.0):
        env = DGraspMotionEnv(references=[ref], action_bound=bound, start_pose="open")  # far from the label
        obs, _ = env.reset(seed=0, options={"reference": ref})
        start = np.abs(env.hand_qpos()[3:] - ref.qpos[3:]).max()
        a = label_tracking_policy(env, obs)
        assert np.abs(a).max() <= bound and not a[:3].any()
        for _ in range(40):
            obs, *_ = env.step(label_tracking_policy(env, obs))
        errors[bound] = np.abs(env.hand_qpos()[3:] - ref.qpos[3:]).max()
        env.close()
    assert errors[100.0] < 0.1 * start and errors[100.0] < errors[1.0]


def test_scripted_approach_close_holds_a_reference_from_its_start():
    """The scripted controller grasps from the reference's pre-grasp start (the env's default, with
    reset noise) through the whole protocol; without its closing phase the same start holds nothing."""
    ref = pinned.bowl()
    env = DGraspMotionEnv(references=[ref])
    try:
        held = run_episode(env, ApproachClosePolicy(), ref, False, seed=0)
        open_hand = run_episode(env, ApproachClosePolicy(latest=10**6, arrive=-1.0), ref, False, seed=0)
    finally:
        env.close()
    assert held["success"] == 1.0 and held["contact_ratio"] > 0.5
    assert open_hand["success"] == 0.0


def test_scripted_holds_is_the_reachability_of_a_reference():
    assert scripted_holds(pinned.bowl(), seeds=(0, 1)) == 1.0
    assert scripted_holds(pinned.chef_can()) == 0.0  # the closing hand pushes it away


def test_stop_on_failure_ends_a_failing_episode_early_with_the_same_success():
    chef_can, bowl = pinned.chef_can(), pinned.bowl()  # the scripted controller drops the first, holds the second
    env = DGraspMotionEnv(references=[chef_can, bowl])
    try:
        for ref, held in ((chef_can, 0.0), (bowl, 1.0)):
            full = run_episode(env, ApproachClosePolicy(), ref, False, seed=0)
            early = run_episode(env, ApproachClosePolicy(), ref, False, seed=0, stop_on_failure=True)
            assert full["success"] == early["success"] == held
            assert (env.steps < env.max_steps) == (held == 0.0)  # the failing one stopped before its end
    finally:
        env.close()


def test_evaluate_in_worker_processes_gives_the_same_episodes():
    refs = load_reference_set("ycb", "right", "test")[:3]
    one = evaluate(ApproachClosePolicy(), refs, seed=5)
    two = evaluate(ApproachClosePolicy(), refs, seed=5, workers=2)
    assert [e["success"] for e in one] == [e["success"] for e in two]
    np.testing.assert_array_equal([e["sim_dist"] for e in one], [e["sim_dist"] for e in two])
    with pytest.raises(ValueError, match="workers"):
        evaluate(zero_policy, refs, workers=0)


def test_scripted_close_heads_for_the_pinch_on_pinch_references(tmp_path, monkeypatch):
    """A pinch reference (the generator's fallback on small objects: a 3.5 cm nut) is held by the
    scripted approach+close only because it closes towards the pinch, as the generator did."""
    ((entry, path),) = write_unseen_meshes(tmp_path, ["hex_nut"])
    nut = from_mesh(path, density=entry.density, name=str(path))  # the env loads it by this name
    ref = generate(nut, n=1, seed=0, config=GeneratorConfig(table=False))[0]
    assert ref.quality["pinch"] == 1.0
    assert scripted_holds(ref, asset=nut) == 1.0
    monkeypatch.setattr(approach_close, "_PINCH", approach_close._CLOSED)
    assert scripted_holds(ref, asset=nut) == 0.0


def test_a_zero_residual_on_the_approach_close_base_controller_is_the_scripted_controller():
    """base_controller='approach_close': the env adds the scripted action, so a zero policy replays
    ApproachClosePolicy's episode bit for bit, and the action is a residual on it."""
    ref = pinned.bowl()
    scripted, residual = DGraspEnv(references=[ref]), DGraspEnv(references=[ref], base_controller="approach_close")
    try:
        obs, _ = scripted.reset(seed=3)
        residual.reset(seed=3)
        controller, zero = ApproachClosePolicy(), np.zeros(51, np.float32)
        for _ in range(25):
            obs, *_ = scripted.step(controller(scripted, obs))
            residual.step(zero)
        np.testing.assert_array_equal(scripted.hand_qpos(), residual.hand_qpos())
        push = np.zeros(51, np.float32)
        push[6:] = -1.0  # opening every finger against the controller's closing
        residual.step(push)
        scripted.step(controller(scripted, obs))
        assert np.abs(residual.hand_qpos()[6:] - scripted.hand_qpos()[6:]).max() > 1e-3
    finally:
        scripted.close()
        residual.close()
    with pytest.raises(ValueError, match="base_controller"):
        DGraspEnv(references=[ref], base_controller="pd")


def test_scripted_close_with_a_margin_heads_part_way_from_the_label_to_the_closed_pose():
    """margin m: the fingers' target is label + m · (closed − label) (m = 1: the closed pose)."""
    from types import SimpleNamespace

    from hoi_gym.approach_close import _CLOSED

    label = np.zeros(51)
    label[6:] = 0.2
    episode = SimpleNamespace(hand_qpos=lambda: label.copy(), steps=0, action_bound=100.0,
                              reference=SimpleNamespace(qpos=label, quality={}))
    big = 10.0**6  # no torque cap: the action is the gain times the finger error
    full = ApproachClosePolicy(torque=big, arrive=1.0)(episode)[6:]
    part = ApproachClosePolicy(torque=big, arrive=1.0, margin=0.3)(episode)[6:]
    np.testing.assert_allclose(part, 0.3 * full, rtol=1e-5, atol=1e-7)
    assert np.abs(full).max() > 0 and np.allclose(np.sign(full), np.sign(_CLOSED - 0.2))
