"""``hoi`` CLI smoke tests: train (and resume), plot, eval, and clear errors for bad input."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from hoi_agents import registry
from hoi_agents.cli import config_from_args, flag, main, parser

TINY = ["--env.objects", "ycb/025_mug", "--env.max-episode-steps", "10", "--steps-per-env", "10",
        "--envs-per-worker", "1", "--workers", "1", "--checkpoint-every", "1", "--eval-every", "0"]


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


def leaves(cfg, prefix: str = "") -> list[str]:
    """The dotted names of every leaf field of the dataclass ``cfg``."""
    return [name for f in dataclasses.fields(cfg) for name in (
        leaves(getattr(cfg, f.name), f"{prefix}{f.name}.") if dataclasses.is_dataclass(getattr(cfg, f.name))
        else [prefix + f.name])]


def help_lines(monkeypatch, capsys, argv: list[str], algorithm: str = "ppo") -> list[str]:
    monkeypatch.setenv("COLUMNS", "2000")  # no wrapped help
    with pytest.raises(SystemExit):
        parser(algorithm).parse_args([*argv, "--help"])
    return capsys.readouterr().out.splitlines()


def help_text(lines: list[str], flag_: str) -> str:
    """The help text of ``flag_`` in ``--help``'s ``lines``."""
    i = next(i for i, l in enumerate(lines) if l.strip().startswith(flag_ + " "))
    parts = re.split(r"\s{2,}", lines[i].strip(), maxsplit=1)  # the flag (+ metavar), then its help
    return parts[1] if len(parts) > 1 else lines[i + 1].strip()  # a long flag has its help below


def test_train_help_shows_every_flag_with_help_and_default(monkeypatch, capsys):
    lines = help_lines(monkeypatch, capsys, ["train", "dgrasp"])
    names = leaves(registry.run_config(registry.TASKS["dgrasp"], registry.ALGORITHMS["ppo"]))
    assert {"ppo.gamma", "env.side", "env.reward_weights.contact", "env.grasp_steps"} <= set(names)
    assert "log_every" not in names  # nothing reads log_every: no flag
    for name in names:
        text = help_text(lines, flag(name))
        assert len(text) > len("(default: x)") + 5 and "(default: " in text, name
    for flag_, text in (("--ppo.gamma", "discount, in (0, 1] (default: 0.996)"),
                        ("--env.side", "hand: 'right' or 'left' (default: right)"),  # hoi_gym's DGraspConfig says it
                        ("--env.episode-steps", "ends the episodes, as for gym.make(\"HOI/DGrasp-v0\") (default: none)"),
                        ("--env.reward-weights.position", "w_x: keypoint position reward r_x (default: 2.0)"),
                        ("--algo", "(default: ppo)")):
        assert text in help_text(lines, flag_), flag_


def test_optional_fields_take_none():
    cfg = config_from_args(parser().parse_args(["train", "dgrasp", "--run-dir", "x", "--env.episode-steps", "50"]))
    assert cfg.env.episode_steps == 50
    cfg = config_from_args(parser().parse_args(["train", "dgrasp", "--run-dir", "x", "--env.episode-steps", "None"]))
    assert cfg.env.episode_steps is None
    with pytest.raises(SystemExit):  # argparse: invalid int value
        parser().parse_args(["train", "dgrasp", "--run-dir", "x", "--env.episode-steps", "many"])


@dataclass(frozen=True)
class ToyEnv:
    speed: float = 1.0               # how fast the toy runs
    names: tuple[str, ...] = ()      # the toys

    def validate(self, spell=str):
        if not self.speed > 0:
            raise ValueError(f"{spell('speed')} must be > 0, got {self.speed}")


@dataclass(frozen=True)
class ToyHyper:
    rate: float = 0.1                # the toy algorithm's step size


@dataclass
class ToyRun:
    env: ToyEnv = field(default_factory=ToyEnv)
    toy: ToyHyper = field(default_factory=ToyHyper)
    iterations: int = 2              # toy iterations

    def validate(self, spell=str):
        self.env.validate(lambda name: spell(f"env.{name}"))


def test_a_registered_task_and_algorithm_get_their_subcommands_and_flags(monkeypatch, capsys):
    """Registering a task and an algorithm (no change to the CLI) adds ``hoi train toy``, ``--algo
    toyalgo`` and their flags; unknown names are one line listing the registered ones."""
    monkeypatch.setattr(registry, "TASKS", dict(registry.TASKS))
    monkeypatch.setattr(registry, "ALGORITHMS", dict(registry.ALGORITHMS))
    registry.register_task(registry.Task("toy", "a toy task", ToyEnv, ("Toy-v0",)))
    registry.register_algorithm(registry.Algorithm("toyalgo", "a toy algorithm", ToyRun, "toys:Trainer"))
    with pytest.raises(ValueError, match="'toy' is registered already"):
        registry.register_task(registry.Task("toy", "another", ToyEnv, ()))
    args = parser("toyalgo").parse_args(["train", "toy", "--algo", "toyalgo", "--run-dir", "x", "--env.speed", "2",
                                         "--env.names", "a", "b", "--toy.rate", "0.5"])
    assert config_from_args(args) == ToyRun(env=ToyEnv(2.0, ("a", "b")), toy=ToyHyper(0.5))
    with pytest.raises(SystemExit, match=r"^hoi: error: --env.speed must be > 0, got 0.0$"):
        config_from_args(parser("toyalgo").parse_args(["train", "toy", "--algo", "toyalgo", "--run-dir", "x",
                                                       "--env.speed", "0"]))
    ppo = config_from_args(parser().parse_args(["train", "toy", "--run-dir", "x", "--ppo.lr", "1e-3"]))
    assert ppo.env == ToyEnv() and ppo.ppo.lr == 1e-3  # PPO's run config with the toy's env
    lines = help_lines(monkeypatch, capsys, ["train", "toy", "--algo", "toyalgo"], "toyalgo")
    assert help_text(lines, "--env.speed") == "how fast the toy runs (default: 1.0)"
    assert help_text(lines, "--toy.rate") == "the toy algorithm's step size (default: 0.1)"
    assert "toyalgo (a toy algorithm)" in help_text(lines, "--algo")
    assert not any("--ppo." in l for l in lines)  # the flags are the chosen algorithm's
    for argv, message in ((["train", "nope"], "unknown task 'nope' for hoi train; registered: dgrasp, handover, artigrasp, toy"),
                          (["train", "toy", "--algo", "sac", "--run-dir", "x"],
                           "unknown algorithm 'sac' (--algo); registered: ppo, td3, td3bc, bc, grasp-predictor, mappo, toyalgo"),
                          (["eval", "toy"], "unknown task 'toy' for hoi eval; registered: dgrasp, handover, artigrasp")):  # no evaluation
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == f"hoi: error: {message}"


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
    assert set(result["motion"]["Ours (PPO)"]) == {"easy", "hard"} and "Flat-RL" not in result["motion"]
    table = out.with_suffix(".md").read_text()
    assert "| Ours (PPO) |" in table and "| Label+IK |" in table and "easy: MPE [m]" in table


@pytest.mark.slow
def test_eval_adds_the_flat_rl_row_to_the_motion_table(tmp_path):
    """--flat-policy: a run trained with --env.flat true (its success evaluated while training in the
    flat env too) evaluated on the grasping policy's references and goals, in its own env (the flat
    one: its observation holds the goal)."""
    runs = {name: tmp_path / name for name in ("grasp", "flat")}
    flat_flags = ("--env.flat", "true", "--eval-every", "1", "--eval-references", "1", "--eval-seeds", "1")
    for name, extra in (("grasp", ()), ("flat", flat_flags)):
        r = hoi("train", "dgrasp", "--run-dir", str(runs[name]), "--iterations", "1", "--quiet", *TINY, *extra,
                cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert "success evaluation" not in r.stderr  # --quiet: no bar of the in-training evaluation either
    assert (runs["flat"] / "progress.csv").read_text().splitlines()[1].split(",")[-1] in ("0.0", "1.0")
    out = tmp_path / "table"
    r = hoi("eval", "dgrasp", "--policy", str(runs["grasp"] / "checkpoint.pt"), "--splits", "test", "--limit", "1",
            "--out", str(out), "--motion", "--goals", "2", "--flat-policy", str(runs["flat"]),
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    result = json.loads(out.with_suffix(".json").read_text())
    assert set(result["motion"]) == {"Ours (PPO)", "Ours + static grasp", "Flat-RL"}
    for goal_range in ("easy", "hard"):
        flat = result["motion"]["Flat-RL"][goal_range]
        assert flat["episodes"] == 2 and np.isfinite(flat["mpe"])
        assert flat["mpe"] != result["motion"]["Ours (PPO)"][goal_range]["mpe"]  # another policy, another episode
    assert result["meta"]["flat_policy"] == str(runs["flat"]) and "flat_training" in result["meta"]
    assert "| Flat-RL |" in out.with_suffix(".md").read_text()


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
        _, err = proc.communicate(timeout=180)  # shutting 2 workers down takes a while on a loaded machine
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


@pytest.mark.parametrize("columns, algorithm", [
    # D-Grasp TD3's progress.csv (it has a loss_bc column too, as the handover's TD3 + BC has)
    (["iteration", "frames", "episode_return", "eval_success", "loss_qvalue", "q", "loss_actor", "loss_bc", "fps"],
     "TD3"),
    (["iteration", "frames", "loss", "train_auc", "val_auc", "val_precision", "val_recall", "val_accuracy"],
     "grasp predictor"),
])
def test_plot_reads_d_grasp_td3_and_grasp_predictor_runs(tmp_path, columns, algorithm):
    from hoi_agents import plot

    rows = [",".join(columns)] + [",".join(str(i + j / 10) if c != "eval_success" or i == 2 else "nan"
                                           for j, c in enumerate(columns)) for i in range(1, 4)]
    (tmp_path / "progress.csv").write_text("\n".join(rows) + "\n")
    cols = plot.read_progress(tmp_path / "progress.csv")
    name, shown = plot.panels(cols)
    assert name == algorithm and all(key in columns for key, _ in shown)
    out = plot.plot_progress(tmp_path)
    assert out.stat().st_size > 10_000
    import matplotlib.image

    assert matplotlib.image.imread(out).shape[:2] == (600, 400 * ((len(shown) + 1) // 2))
