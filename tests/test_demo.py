"""The README's main job runs end to end and reports what happened."""

import numpy as np
from PIL import Image

from hoi_gym import demo


def test_demo_runs_and_writes_images(tmp_path, capsys):
    result = demo.main(["--hold", "0.5", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "grasp reference" in out and ("HELD" if result.held else "DROPPED") in out
    assert result.held == (result.slip < demo.HELD_SLIP_M and result.contact_links > 0)
    assert np.isfinite(result.slip) and 0 <= result.contact_links <= 16
    if not result.held:  # a dropped object falls towards the floor, 0.5 m below the table top
        assert result.drop > 0.05
    for name in ("grasp.png", "hold.png"):
        img = np.asarray(Image.open(tmp_path / name))
        assert img.shape == (480, 640, 3) and img.std() > 5
