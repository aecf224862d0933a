"""The grasp predictor on bad input: clear errors naming the argument (the model's callable, the policy's
``grasp``, checkpoints of another kind, the data generator's scene, the CLI flags)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import torch

from hoi_agents import checkpoint, cli
from hoi_agents.grasp_data import label_scene
from hoi_agents.grasp_predictor import GraspPredictor, GraspPredictorNet, load_grasp_predictor
from hoi_agents.handover_models import make_actor
from hoi_agents.handover_policy import ActorPolicy, grasp_decision, load_actor_policy
from hoi_agents.handover_sizes import NetSizes
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.experts import HandoverExpert
from hoi_gym.human.sets import load_handover_set

NET = NetSizes(points=32, sa1_centres=4, sa1_samples=4, sa1_widths=(8,), sa2_centres=2, sa2_samples=4,
               sa2_widths=(8,), sa3_widths=(8,), fc_widths=(8,))


def test_the_callable_and_the_policys_grasp_refuse_bad_arguments(tmp_path):
    net = GraspPredictorNet(NET, 8)
    with pytest.raises(TypeError, match="net must be a GraspPredictorNet, got Linear"):
        GraspPredictor(torch.nn.Linear(2, 1), 32)
    with pytest.raises(ValueError, match="threshold"):
        GraspPredictor(net, 32, threshold=1.5)
    with pytest.raises(ValueError, match="points"):
        GraspPredictor(net, 0)
    with pytest.raises(ValueError, match="obs must be a HOI/Handover-v0 observation"):
        GraspPredictor(net, 32)(np.zeros((1024, 5)))
    with pytest.raises(TypeError, match="grasp must be 'expert', a GraspPredictor or the path"):
        grasp_decision(0.9)
    with pytest.raises(FileNotFoundError, match="no checkpoint at"):
        ActorPolicy(make_actor(sizes=NET), 32, grasp=str(tmp_path / "none"))
    td3bc = tmp_path / "td3bc.pt"
    checkpoint.save_atomic({"config": {"stage": 1}, "actor": {}, "learner": {}}, td3bc)
    with pytest.raises(ValueError, match="is not a grasp-predictor checkpoint"):
        load_grasp_predictor(td3bc)
    with pytest.raises(ValueError, match="is not a grasp-predictor checkpoint"):
        load_actor_policy(td3bc, grasp=td3bc)


def test_the_data_generator_and_the_cli_name_the_bad_argument(tmp_path):
    env = HandoverEnv(scenes=load_handover_set("ycb", "s0", "test")[2:3])
    try:
        with pytest.raises(ValueError, match="scene"):
            label_scene(env, HandoverExpert(), 1, 3, 0, 0.01, 0.1)
        with pytest.raises(ValueError, match="n"):
            label_scene(env, HandoverExpert(), 0, 0, 0, 0.01, 0.1)
        with pytest.raises(ValueError, match="actor_every"):
            label_scene(env, HandoverExpert(), 0, 3, 0, 0.01, 0.1, actor=lambda obs: np.zeros(6), actor_every=0)
    finally:
        env.close()
    base = ["train", "handover", "--algo", "grasp-predictor", "--run-dir", str(tmp_path / "g")]
    for flags, named in [(["--threshold", "1.5"], "--threshold must be in [0, 1]"),
                         (["--data.noise-scales", "-1"], "--data.noise-scales needs one or more scales >= 0"),
                         (["--val-share", "1"], "--val-share must be in [0, 1)"),
                         (["--data.poses-per-scene", "0"], "--data.poses-per-scene must be positive"),
                         (["--data.actor-every", "0"], "--data.actor-every must be positive"),
                         (["--data.workers", "0"], "--data.workers must be positive")]:
        with pytest.raises(SystemExit, match="^" + re.escape(f"hoi: error: {named}")):
            cli.main([*base, *flags])
    with pytest.raises(SystemExit, match="no checkpoint at .*none.pt"):  # before any env or data
        cli.main([*base, "--data.actor", str(tmp_path / "none.pt")])
    with pytest.raises(SystemExit, match="--grasp g: the grasp decision of a TD3 . BC checkpoint"):
        cli.main(["eval", "handover", "--policy", "expert", "--grasp", "g"])
    for argv, named in ((["--policy", "expert", "--grasp-threshold", "0.5"],
                         "--grasp-threshold: the grasp decision of a TD3 + BC checkpoint"),
                        (["--policy", "bundled", "--grasp", "expert", "--grasp-threshold", "0.5"],
                         "--grasp-threshold: bundled decides with the expert"),
                        (["--policy", "bundled", "--grasp-threshold", "1.5"], "--grasp-threshold must be in [0.0, 1.0]")):
        with pytest.raises(SystemExit, match=re.escape(named)):
            cli.main(["eval", "handover", *argv, "--out", str(tmp_path / "e")])
    assert not list(tmp_path.glob("e.*"))
