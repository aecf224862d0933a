"""The README's main job runs end to end and reports what happened."""

import numpy as np
from PIL import Image

from hoi_gym import demo


def test_demo_runs_and_writes_images(tmp_path, capsys):
    result = demo.main(["--hold", "0.5", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    held = result["success"] == 1.0
    assert "grasp reference" in out and ("HELD" if held else "DROPPED") in out
    assert not result["sim_unstable"] and np.isfinite(result["sim_dist"]) and 0 <= result["contact_ratio"] <= 1
    if not held:  # a dropped object falls towards the floor, 0.5 m below the table top
        assert result["drop_m"] > 0.05
    for name in ("grasp.png", "hold.png"):
        img = np.asarray(Image.open(tmp_path / name))
        assert img.shape == (480, 640, 3) and img.std() > 5
