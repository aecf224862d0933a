"""examples/torchrl_ppo_dgrasp.py: trains with hoi-agents' TorchRL PPO for a few hundred frames, then
evaluates the checkpoint; rerunning the script resumes the run, and refuses other settings."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "torchrl_ppo_dgrasp.py"


def run(run_dir: Path, iterations: int, *extra: str) -> subprocess.CompletedProcess:
    args = ["--iterations", str(iterations), "--workers", "1", "--envs-per-worker", "2", "--steps", "50",
            "--eval-episodes", "1", "--run-dir", str(run_dir), *extra]
    return subprocess.run([sys.executable, str(SCRIPT), *args], cwd=ROOT, env={**os.environ, "MUJOCO_GL": "egl"},
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_torchrl_example_trains_resumes_and_evaluates(tmp_path):
    proc = run(tmp_path / "run", 2)  # 2 x 2 envs x 50 steps = 200 frames
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert re.search(r"iteration 2: episode return -?\d", proc.stdout), proc.stdout
    assert "evaluation on 1 test references: success" in proc.stdout
    assert (tmp_path / "run" / "curves.png").is_file()
    proc = run(tmp_path / "run", 3)  # continues from the checkpoint
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "iteration 3:" in proc.stdout
    proc = run(tmp_path / "run", 4, "--objects", "ycb/006_mustard_bottle")  # not the run's objects: refused
    assert proc.returncode != 0 and "env.objects: ('ycb/025_mug',) in the run" in proc.stderr, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr and "iteration 4" not in proc.stdout
