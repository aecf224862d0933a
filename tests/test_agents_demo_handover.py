"""The handover demo (``python -m hoi_agents.demo handover``): the scene search, both episodes'
report, the GIF at the simulated rate with the point-cloud inset, the still at the grasp decision,
and its refusals."""

import re

import numpy as np
import pytest
from PIL import Image

from gif_frames import gif_frames

from hoi_agents import demo
from hoi_agents.demo_handover import INSET
from hoi_agents.handover_policy import bundled_actor_path, load_actor_policy
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.handover_benchmark import run_episode
from hoi_gym.experts import HandoverExpert

W, H = 160, 120


def test_expert_demo_on_a_scene_writes_the_episode_at_the_sim_rate_with_the_cloud_inset(tmp_path, capsys):
    out = tmp_path / "demo"
    result = demo.main(["handover", "--policy", "expert", "--scene", "2", "--size", str(W), str(H),
                        "--out", str(out)])
    text = capsys.readouterr().out
    episode = result["policy"]
    # the benchmark's own episode of the same scene and seed: the recording does not change it
    env = HandoverEnv(subset="test")
    try:
        plain = run_episode(env, HandoverExpert(), 2, seed=2)
    finally:
        env.close()
    same = ('status', 'time', 'steps', 'object_name')
    assert [getattr(episode, k) for k in same] == [getattr(plain, k) for k in same] and episode.success
    assert re.search(rf"expert: success after {plain.time:.2f} s simulated", text)
    frames, durations = gif_frames(out / "handover.gif")
    assert result["gif"]["frames"] == len(frames) > 20
    # one frame per action period (0.15 s; the gripper's close a longer one), the last held 1.5 s
    assert durations[-1] == 1500 and durations[0] == 150
    assert abs(sum(durations[:-1]) / 1000 - episode.time) < 0.02 * len(frames)
    # the inset (top right) shows object points (orange) in most frames, and more once the gripper is near
    side = int(H * INSET)
    insets = [frame[4:4 + side, W - 4 - side:W - 4] for frame in frames]
    orange = [int(((i[..., 0] > 200) & (i[..., 1] > 100) & (i[..., 1] < 180) & (i[..., 2] < 80)).sum()) for i in insets]
    assert np.mean([n > 5 for n in orange]) > 0.8 and orange[-1] > 3 * orange[0]
    # the still is the frame at which the grasp was decided
    still = np.asarray(Image.open(out / "handover.png").convert("RGB")).astype(int)
    k = result["grasp_frame"]
    assert 0 < k < len(frames) - 1
    assert np.abs(still - frames[k]).mean() < 4  # GIF palette
    assert np.abs(still - frames[-1]).mean() > 1


def test_search_shows_the_first_scene_handed_over_and_refusals(tmp_path, capsys):
    result = demo.main(["handover", "--policy", "expert", "--seed", "0", "--budget", "2", "--size", str(W), str(H),
                        "--out", str(tmp_path / "s")])
    text = capsys.readouterr().out
    assert result["policy"].success and result["scene"] == result["tried"][-1]
    assert f"showing scene {result['scene']} of the 34 s0 test scenes" in text
    assert "the first of" in result["why"]
    for argv, message in ((["--policy", "expert", "--scene", "99"], "--scene 99: the s0 test subset has scenes 0-33"),
                          (["--policy", "expert", "--budget", "0"], "--budget must be at least 1"),
                          (["--policy", str(tmp_path / "none.pt")], "no checkpoint at")):
        with pytest.raises(SystemExit):
            demo.main(["handover", *argv, "--out", str(tmp_path / "x")])
        assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_the_bundled_actor_hands_over_with_its_own_grasp_predictor(tmp_path, capsys):
    policy = load_actor_policy()
    assert bundled_actor_path().stat().st_size < 2_000_000
    assert policy.decision == "predicted grasp, threshold 0.3" and policy.meta["frames"] > 10_000
    result = demo.main(["handover", "--scene", "11", "--size", str(W), str(H), "--out", str(tmp_path / "b")])
    assert result["policy"].success  # results/handover_bundled_s0_test.md: scene 11 (the banana) is handed over
    assert "bc warm start (predicted grasp, threshold 0.3), iteration 40: success" in capsys.readouterr().out
