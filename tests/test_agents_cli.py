"""``hoi`` CLI smoke tests: train (and resume), plot, eval, and clear errors for bad input."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hoi_agents.cli import config_from_args, parser

TINY = ["--env.objects", "ycb/025_mug", "--env.max-episode-steps", "10", "--steps-per-env", "10",
        "--envs-per-worker", "1", "--workers", "1", "--checkpoint-every", "1"]


def hoi(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m hoi_agents.cli *args``; TimeoutExpired if it has not exited after ``timeout`` s."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run([sys.executable, "-m", "hoi_agents.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_every_config_field_is_a_flag():
    args = parser().parse_args(["train", "dgrasp", "--run-dir", "x", "--ppo.lr", "3e-4", "--env.contact-reward",
                                "false", "--env.objects", "a", "b", "--iterations", "7", "--ppo.hidden", "64", "64"])
    cfg = config_from_args(args)
    assert cfg.ppo.lr == 3e-4 and cfg.env.contact_reward is False and cfg.env.objects == ("a", "b")
    assert cfg.iterations == 7 and cfg.ppo.hidden == (64, 64) and cfg.ppo.gamma == 0.996  # the rest: defaults
    with pytest.raises(SystemExit):
        config_from_args(parser().parse_args(["train", "dgrasp", "--run-dir", "x", "--env.side", "middle"]))
    with pytest.raises(SystemExit):
        parser().parse_args(["train", "dgrasp", "--run-dir", "x", "--env.goal-space", "maybe"])


def test_train_help_shows_every_flag_with_help_and_default(monkeypatch, capsys):
    import dataclasses
    from hoi_agents.cli import flag
    from hoi_agents.config import TrainConfig

    monkeypatch.setenv("COLUMNS", "400")  # no wrapped help
    with pytest.raises(SystemExit):
        parser().parse_args(["train", "dgrasp", "--help"])
    lines = capsys.readouterr().out.splitlines()
    names = [f"{f.name}.{g.name}" if dataclasses.is_dataclass(f.default_factory) else f.name
             for f in dataclasses.fields(TrainConfig)
             for g in (dataclasses.fields(f.default_factory) if dataclasses.is_dataclass(f.default_factory) else [f])]
    assert "ppo.gamma" in names and "log_every" not in names  # nothing reads log_every: no flag
    for name in names:
        i = next(i for i, l in enumerate(lines) if l.strip().startswith(flag(name) + " "))
        parts = re.split(r"\s{2,}", lines[i].strip(), maxsplit=1)  # the flag (+ metavar), then its help
        text = parts[1] if len(parts) > 1 else lines[i + 1].strip()  # a long flag has its help below
        line = lines[i]
        assert len(text) > len("(default: x)") + 5 and "(default: " in text, line
    assert any("--ppo.gamma" in l and "discount, in (0, 1] (default: 0.996)" in l for l in lines)


def test_results_files_are_tracked_or_ignored_not_both():
    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        pytest.skip("not a git checkout")
    both = subprocess.run(["git", "ls-files", "--cached", "--ignored", "--exclude-standard"], cwd=root,
                          capture_output=True, text=True, check=True).stdout.split()
    assert both == []


@pytest.mark.slow
def test_train_resume_plot_eval(tmp_path):
    run = tmp_path / "run"
    r = hoi("train", "dgrasp", "--run-dir", str(run), "--iterations", "1", "--quiet", *TINY, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (run / "checkpoint.pt").is_file() and json.loads((run / "config.json").read_text())["iterations"] == 1
    again = hoi("train", "dgrasp", "--run-dir", str(run), "--iterations", "1", *TINY, cwd=tmp_path)
    assert again.returncode != 0 and "already holds a run" in again.stderr  # nothing overwritten
    r = hoi("train", "dgrasp", "--run-dir", str(run), "--resume", "--iterations", "2", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "iteration 2" in r.stdout and len((run / "progress.csv").read_text().splitlines()) == 3
    r = hoi("plot", str(run), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (run / "curves.png").stat().st_size > 10_000
    out = tmp_path / "table"
    baselines = Path(__file__).resolve().parents[1] / "results" / "dgrasp_baselines.json"
    r = hoi("eval", "dgrasp", "--policy", str(run / "checkpoint.pt"), "--splits", "test", "--limit", "1",
            "--out", str(out), "--compare", str(baselines), "--motion", "--goals", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    result = json.loads(out.with_suffix(".json").read_text())
    assert result["results"]["Ours (PPO)"]["test"]["episodes"] == 1
    assert result["results"]["Label+PD"]["test"] == json.loads(baselines.read_text())["results"]["Label+PD"]["test"]
    assert set(result["motion"]["Ours (PPO)"]) == {"easy", "hard"}
    table = out.with_suffix(".md").read_text()
    assert "| Ours (PPO) |" in table and "| Label+IK |" in table and "easy: MPE [m]" in table


def test_bad_input_is_named(tmp_path):
    r = hoi("train", "dgrasp", "--run-dir", str(tmp_path / "none"), "--resume", cwd=tmp_path)
    assert r.returncode != 0 and "no checkpoint" in r.stderr
    r = hoi("eval", "dgrasp", "--policy", str(tmp_path / "missing.pt"), cwd=tmp_path)
    assert r.returncode != 0 and "no checkpoint" in r.stderr
    r = hoi("plot", str(tmp_path), cwd=tmp_path)
    assert r.returncode != 0 and "progress.csv" in r.stderr


@pytest.mark.slow
def test_ctrl_c_stops_training_and_keeps_the_checkpoint(tmp_path):
    """SIGINT (Ctrl-C) while two collector workers run: the command exits with 130, names the
    checkpointed iteration, and the run resumes from that checkpoint."""
    import signal
    import time

    run = tmp_path / "run"
    flags = [*TINY[:-4], "--workers", "2", "--checkpoint-every", "1", "--quiet"]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.Popen(  # SIGINT restored to the default, whatever the test runner's parent set
        [sys.executable, "-m", "hoi_agents.cli", "train", "dgrasp", "--run-dir", str(run), "--iterations",
         "100000", *flags], cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        progress = run / "progress.csv"
        deadline = time.monotonic() + 240
        # header + 4 rows: row 4 is appended after checkpoint 3 is saved, so at least 3 is on disk
        while not (progress.exists() and len(progress.read_text().splitlines()) > 4):
            assert proc.poll() is None and time.monotonic() < deadline, "training did not get going"
            time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    saved = int(err.rsplit("holds iteration ", 1)[1].split(";")[0])
    assert saved >= 3 and "--resume" in err
    import torch
    assert torch.load(run / "checkpoint.pt", weights_only=False)["iteration"] == saved
    r = hoi("train", "dgrasp", "--run-dir", str(run), "--resume", "--iterations", str(saved + 1), "--quiet",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"trained to iteration {saved + 1}" in r.stdout
