"""examples/handover_expert.py: the expert hands a scene's object over and writes the README's pictures."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "handover_expert.py"


def test_handover_example_succeeds_and_writes_its_pictures(tmp_path):
    out = tmp_path / "handover"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--scene", "2", "--out", str(out)], cwd=ROOT,
                          env={**os.environ, "MUJOCO_GL": "egl"}, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "success" in proc.stdout, proc.stdout
    strip = np.asarray(Image.open(f"{out}.png"))
    parts = [np.asarray(Image.open(f"{out}_{name}.png")) for name in ("scene", "wrist", "points")]
    assert strip.shape[1] == sum(p.shape[1] for p in parts) and all(p.shape[0] == strip.shape[0] for p in parts)
    points = parts[2].reshape(-1, 3)
    assert ((points[:, 0] > 200) & (points[:, 2] < 100)).mean() > 0.02  # the object's orange points
