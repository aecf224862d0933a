"""The README's main job runs end to end and reports what happened."""

import numpy as np
from PIL import Image

from hoi_gym import demo


def test_demo_runs_and_writes_images(tmp_path, capsys):
    result = demo.main(["--hold", "0.5", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "grasp reference" in out and ("HELD" in out or "DROPPED" in out)
    assert np.isfinite(result.slip) and result.contact_links >= 0
    for name in ("grasp.png", "hold.png"):
        img = np.asarray(Image.open(tmp_path / name))
        assert img.shape == (480, 640, 3) and img.std() > 5
