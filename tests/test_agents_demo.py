"""The README's main job: the demo chooses a reference a shipped method holds, runs both methods on
it, reports, and writes a labelled GIF at the simulation's rate and stills."""

import math
import re

import mujoco
import numpy as np
import pytest
from PIL import Image

from gif_frames import gif_frames

from hoi_agents import demo
from hoi_agents.policy import bundled_policy_path, load_policy
from hoi_gym.envs.dgrasp import FRAME_SKIP, GRASP_STEPS
from hoi_gym.grasps import load_reference_set
from hoi_gym.metrics import window_steps
from hoi_gym.sim import hand_object_scene
from hoi_gym.sim.scene import TIMESTEP
from hoi_gym.sim.render import SceneRenderer, goal_markers
from hoi_gym.objects import load_object

W, H = 160, 120
WINDOW = 1.0  # seconds held after the table drops (the demo's --window): a short episode


def test_bundled_policy_ships_with_its_config():
    policy = load_policy()
    assert bundled_policy_path().stat().st_size < 1_000_000
    assert policy.config.env.side == "right" and policy.config.env.split == "train"
    # trained: PPO frames, or (today) the warm start on the scripted controller's demonstrations
    assert policy.meta["frames"] > 0 or (policy.config.ppo.demos == "scripted" and policy.meta["warm_start_h"] > 0)
    assert policy.obs_dim == 279 and policy.act_dim == 51
    assert (bundled_policy_path().with_suffix(".json")).is_file()


def _has_colour(img, rgb, tol=40):
    return bool(np.any(np.all(np.abs(img - np.array(rgb)) < tol, axis=-1)))


def test_demo_chooses_and_reports_a_reference(tmp_path, capsys):
    result = demo.main(["--out", str(tmp_path), "--size", str(W), str(H), "--window", str(WINDOW)])
    out = capsys.readouterr().out
    # the search is printed, then the choice with its reason
    refs = load_reference_set("ycb", "right", "test")
    m = re.search(r"showing reference (\d+) of the (\d+) test references: (\S+) — (.+)", out)
    assert m, out
    index = int(m.group(1))
    assert index == result["reference"] and int(m.group(2)) == len(refs)
    assert m.group(3) == refs[index].object_name == result["object"]
    assert m.group(4) == result["why"]
    tried = re.findall(r"reference (\d+) \(\S+\): the policy (holds|drops) it", out)
    assert 1 <= len(tried) <= demo.POLICY_BUDGET
    if result["policy"]["success"] == 1.0 and "policy holds it" in result["why"]:
        assert tried[-1] == (str(index), "holds")
    else:  # the fallback: every policy candidate dropped, Label+PD held the chosen one
        assert [t[1] for t in tried] == ["drops"] * demo.POLICY_BUDGET
        assert f"holds none of the first {demo.POLICY_BUDGET}" in result["why"]
        if "Label+PD holds" in result["why"]:
            assert result["label_pd"]["success"] == 1.0
            assert re.search(rf"reference {index} \(\S+\): Label\+PD holds it", out)
    for name in (demo.POLICY_NAME, demo.LABEL_PD_NAME):
        assert re.search(re.escape(name) + r": (HELD|DROPPED|the simulation)", out)
    for r in (result["policy"], result["label_pd"]):
        assert r["sim_unstable"] or (np.isfinite(r["mpe"]) and np.isfinite(r["sim_dist"]))

    # the GIF: the policy's episode, then Label+PD's, every VIDEO_EVERY control steps, at the sim rate
    frames, durations = gif_frames(tmp_path / "demo.gif")
    assert frames[0].shape == (H, W, 3)
    env_dt = TIMESTEP * FRAME_SKIP
    states = GRASP_STEPS + window_steps(env_dt, WINDOW) + 1  # reset state + one per control step
    per_episode = len(range(0, states, demo.VIDEO_EVERY)) + (0 if (states - 1) % demo.VIDEO_EVERY == 0 else 1)
    stable = [not r["sim_unstable"] for r in (result["policy"], result["label_pd"])]
    if all(stable):
        assert result["gif"]["segments"] == [per_episode, per_episode]
    segments = result["gif"]["segments"]
    assert len(frames) == len(durations) == sum(segments) and len(segments) == 2
    start = 0
    for seg, r in zip(segments, (result["policy"], result["label_pd"])):
        d = durations[start:start + seg]
        assert d[-1] == 1000 * demo.HOLD_S  # the hold at the end
        assert all(abs(x - 1000 * env_dt * demo.VIDEO_EVERY) <= 10 for x in d[:-2])
        if all(stable):  # the frames span the episode's simulated time, to the format's 10 ms
            assert abs(sum(d[:-1]) - 1000 * (states - 1) * env_dt) <= 10
        # labels: a black box with white text top left in every frame; the verdict only at the end
        seg_frames = frames[start:start + seg]
        for f in (seg_frames[0], seg_frames[-1]):
            corner = f[: H // 6, : W // 2]
            assert (np.abs(corner).sum(axis=-1) < 30).mean() > 0.3 and _has_colour(corner, (255, 255, 255))
        verdict = (90, 255, 90) if r["success"] == 1.0 else (255, 90, 90)
        if not r["sim_unstable"]:
            assert _has_colour(seg_frames[-1][: H // 2], verdict, tol=25)
            assert not _has_colour(seg_frames[-2][: H // 2], verdict, tol=25)
        start += seg
    # the two segments carry different labels (the method names differ in length)
    first_row = [np.abs(frames[i][4:14, :]).sum(axis=-1) < 30 for i in (0, segments[0])]
    assert not np.array_equal(first_row[0], first_row[1])
    # the object is drawn in the demo's object colour (the object is on screen)
    assert _has_colour(frames[0], np.array(demo.OBJECT_RGBA[:3]) * 255, tol=60)

    for name in ("grasp.png", "goal.png"):
        img = np.asarray(Image.open(tmp_path / name))
        assert img.shape == (H, W, 3) and img.std() > 5
        assert _has_colour(img, np.array(demo.OBJECT_RGBA[:3]) * 255, tol=60)


def test_demo_reference_option_skips_the_search(tmp_path, capsys):
    result = demo.main(["--out", str(tmp_path), "--size", "64", "48", "--window", "0.2",
                        "--object", "ycb/025_mug", "--reference", "1"])
    out = capsys.readouterr().out
    assert "choosing a reference" not in out and "the policy drops it" not in out
    mugs = [r for r in load_reference_set("ycb", "right", "test") if r.object_name == "ycb/025_mug"]
    assert f"showing reference 1 of the {len(mugs)} test references of ycb/025_mug" in out
    assert result["object"] == "ycb/025_mug" and result["reference"] == 1
    with pytest.raises(SystemExit, match="--reference 99"):
        demo.main(["--out", str(tmp_path), "--object", "ycb/025_mug", "--reference", "99"])


def test_renderer_draws_goal_markers_and_colour_overrides_without_touching_the_model():
    mug = load_object("ycb/025_mug")
    scene = hand_object_scene(hands=("right",), objects=[mug])
    model, data = scene.model, scene.data
    mujoco.mj_forward(model, data)
    obj = np.flatnonzero(model.geom_bodyid == scene.object_body_id(mug.name))
    before = model.geom_rgba.copy()
    goal = (data.xpos[scene.object_body_id(mug.name)] + [0.0, 0.0, 0.15], np.array([1.0, 0.0, 0.0, 0.0]))
    view = dict(lookat=goal[0], distance=0.5, azimuth=90.0, elevation=0.0)
    with SceneRenderer(model, W, H) as plain, \
            SceneRenderer(model, W, H, geom_rgba={int(g): (1.0, 0.0, 1.0, 1.0) for g in obj}) as tinted:
        bare = plain.render(data, **view).astype(int)
        marked = plain.render(data, markers=goal_markers(*goal, radius=0.03), **view).astype(int)
        magenta = tinted.render(data, **view).astype(int)
    assert np.array_equal(model.geom_rgba, before)  # colours are the renderer's, not the model's
    assert not _has_colour(bare, (255, 0, 255), tol=60) and _has_colour(magenta, (255, 0, 255), tol=60)
    # the goal sphere sits above the mug, centred in the image: the centre changed, the corners did not
    changed = np.abs(marked - bare).sum(axis=-1) > 30
    assert changed[H // 2 - 5:H // 2 + 5, W // 2 - 5:W // 2 + 5].mean() > 0.5
    assert changed[:10, :10].sum() == 0 and changed.mean() < 0.2
    assert len(goal_markers(*goal)) == 4 and math.isclose(goal_markers(*goal, radius=0.02)[0].size[0], 0.02)
