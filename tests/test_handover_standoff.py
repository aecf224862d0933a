"""The "w/o standoff" ablation's switch (``HandoverEnv(grasp_standoff=0)``, ``--env.grasp-standoff 0``):
the grasp phase closes where the gripper is instead of moving 0.08 m forward first, the expert then
plans to the grasp pose itself, and a run's setting travels with its checkpoint to the benchmark."""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
import pytest
from test_agents_td3bc import TINY_NET

from hoi_agents import checkpoint, cli
from hoi_agents.config import to_dict
from hoi_agents.evaluate_handover import add_arguments, prepare_args
from hoi_agents.handover_config import BCConfig, HandoverTask
from hoi_agents.handover_models import make_actor
from hoi_agents.handover_policy import WARM_START
from hoi_gym import frames
from hoi_gym.envs.handover import HandoverEnv, grasp_and_retreat
from hoi_gym.experts import HandoverExpert
from hoi_gym.handover_benchmark import run_episode

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py

SCENE = HandoverTask(subset="test", scenes=(2,))  # an s0 test scene the expert hands over


def approach_steps(env: HandoverEnv) -> np.ndarray:
    """(k, 3) the end-effector's positions after each waypoint of the grasp phase from home, up to the close."""
    env.reset(seed=0, options={"scene": 0, "static_human": True})
    start, seen = env.ee_pose()[0], []
    grasp_and_retreat(env, record=lambda: seen.append(env.ee_pose()[0]))
    return start, np.array(seen)


def test_the_grasp_phase_moves_forward_by_the_standoff_or_closes_in_place():
    forward = HandoverEnv(**SCENE.env_kwargs(), max_time=1.5)  # the grasp phase, then the timeout
    start, seen = approach_steps(forward)
    axis = frames.matrix(forward.ee_pose()[1])[:, 2]
    # 4 waypoints along the gripper axis, 0.08 m in all (the PD's lag: within 1 cm), then the close
    assert np.linalg.norm(seen[3] - start) == pytest.approx(0.08, abs=0.01)
    assert abs(float(np.dot(seen[3] - start, axis))) > 0.06
    in_place = HandoverEnv(**dataclasses.replace(SCENE, grasp_standoff=0.0).env_kwargs(), max_time=1.5)
    start, seen = approach_steps(in_place)
    assert np.linalg.norm(seen[0] - start) < 0.01  # the first waypoint is the close, where it was


def test_without_standoff_the_expert_plans_to_the_grasp_and_hands_over():
    plans = {}
    for standoff in (0.08, 0.0):
        env = HandoverEnv(**dataclasses.replace(SCENE, grasp_standoff=standoff).env_kwargs())
        expert = HandoverExpert()
        env.reset(seed=0, options={"scene": 0, "static_human": True})
        expert.reset(env)
        expert.act(None, env)
        plans[standoff] = expert.plan
    # the same grasp ranks first; its standoff moves 0.08 m back along the approach
    assert plans[0.0].grasp == plans[0.08].grasp
    axis = frames.matrix(plans[0.0].standoff_quat)[:, 2]
    np.testing.assert_allclose(plans[0.0].standoff_pos - plans[0.08].standoff_pos, 0.08 * axis, atol=1e-9)
    episode = run_episode(env, HandoverExpert(), 0, seed=0)  # sequential, the human moving first
    assert episode.status == "success", episode


def test_bad_standoffs_fail_early_and_a_checkpoint_keeps_its_own(tmp_path):
    with pytest.raises(ValueError, match="grasp_standoff must be in"):
        HandoverEnv(grasp_standoff=8.0)
    with pytest.raises(ValueError, match="env.grasp_standoff must be in"):
        dataclasses.replace(SCENE, grasp_standoff=-0.01).validate(lambda name: f"env.{name}")
    cfg = BCConfig(env=dataclasses.replace(SCENE, grasp_standoff=0.0), net=TINY_NET)
    path = checkpoint.save_atomic({"config": to_dict(cfg), "actor": make_actor(False, TINY_NET).state_dict(),
                                   "optim": {},
                                   "iteration": 0, "frames": 0, "algo": WARM_START}, tmp_path / "warm.pt")
    parser = argparse.ArgumentParser()
    add_arguments(parser)

    def prepared(*flags):
        return prepare_args(parser.parse_args(["--policy", str(path), "--out", str(tmp_path / "out"), *flags]))

    assert prepared()[2]["grasp_standoff"] == 0.0
    assert prepared("--grasp-standoff", "0")[2]["grasp_standoff"] == 0.0
    with pytest.raises(ValueError, match="--grasp-standoff 0.08: .* was trained with 0.0"):
        prepared("--grasp-standoff", "0.08")
    expert = prepare_args(parser.parse_args(["--policy", "expert", "--grasp-standoff", "0", "--out",
                                             str(tmp_path / "e")]))
    assert expert[2]["grasp_standoff"] == 0.0
    assert "grasp_standoff" not in prepare_args(parser.parse_args(["--policy", "expert", "--out",
                                                                   str(tmp_path / "e")]))[2]
    with pytest.raises(SystemExit, match="data.actor .* was trained with grasp_standoff 0.0, the labels' grasp phase"):
        cli.main(["train", "handover", "--algo", "grasp-predictor", "--run-dir", str(tmp_path / "g"), "--data.actor",
                  str(path)])  # the predictor's data: the actor's own approaches, labelled at the env's standoff
    with pytest.raises(ValueError, match="--grasp-standoff must be in"):
        prepare_args(parser.parse_args(["--policy", "expert", "--grasp-standoff", "5", "--out", str(tmp_path / "e")]))
