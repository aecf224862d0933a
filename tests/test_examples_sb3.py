"""examples/sb3_ppo_dgrasp.py: HOI/DGrasp-v0 trains with stable-baselines3 PPO, end to end."""

import math
import os
import re
import subprocess
import sys
from pathlib import Path

from stable_baselines3 import PPO

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "sb3_ppo_dgrasp.py"


def test_sb3_ppo_example_trains_saves_and_evaluates(tmp_path):
    out = tmp_path / "ppo_dgrasp.zip"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--timesteps", "400", "--n-envs", "1", "--seed", "0", "--out", str(out)],
        cwd=ROOT, env={**os.environ, "MUJOCO_GL": "egl"}, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert out.is_file() and (tmp_path / "ppo_dgrasp_vecnormalize.pkl").is_file()
    model = PPO.load(out, device="cpu")
    assert model.observation_space.shape == (279,) and model.action_space.shape == (51,)
    ret = re.search(r"evaluation episode return: (\S+)", proc.stdout)
    ratio = re.search(r"evaluation final contact_ratio: (\S+)", proc.stdout)
    assert ret and ratio, proc.stdout[-3000:]
    assert math.isfinite(float(ret.group(1))) and 0.0 <= float(ratio.group(1)) <= 1.0
