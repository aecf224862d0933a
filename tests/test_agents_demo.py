"""The README's main job: the bundled policy's demo runs end to end, reports, and writes its media."""

import numpy as np
from PIL import Image

from hoi_agents import demo
from hoi_agents.policy import bundled_policy_path, load_policy


def test_bundled_policy_ships_with_its_config():
    policy = load_policy()
    assert bundled_policy_path().stat().st_size < 1_000_000
    assert policy.config.env.side == "right" and policy.config.env.split == "train"
    assert policy.meta["frames"] > 0 and policy.obs_dim == 279 and policy.act_dim == 51
    assert (bundled_policy_path().with_suffix(".json")).is_file()


def test_demo_runs_and_writes_media(tmp_path, capsys):
    result = demo.main(["--out", str(tmp_path), "--size", "160", "120"])
    out = capsys.readouterr().out
    for name in ("learned policy", "Label+PD"):
        assert name in out
    for r in result.values():
        assert r["sim_unstable"] or (np.isfinite(r["mpe"]) and np.isfinite(r["sim_dist"]))
    gif = Image.open(tmp_path / "demo.gif")  # (pillow merges identical consecutive frames)
    assert gif.n_frames > 10 and gif.size == (160, 120)
    for name in ("grasp.png", "goal.png"):
        img = np.asarray(Image.open(tmp_path / name))
        assert img.shape == (120, 160, 3) and img.std() > 5
