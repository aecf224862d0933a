"""``hoi`` on bad input: one line ``hoi: error: ...`` naming the problem, before any work starts, with
nothing already saved lost; and every way out of ``hoi train`` stops its worker processes (the
subprocess tests would hit their timeout if a command hung)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hoi_agents import cli
from test_agents_cli import TINY, hoi

HANG = 180  # s: generous bound for a command that must exit (a hang never ends)
TWO_WORKERS = [*TINY[:-4], "--workers", "2", "--checkpoint-every", "1", "--quiet"]


def error(argv: list[str], capsys=None) -> str:
    """The one-line message ``hoi`` exits with for ``argv`` (in-process)."""
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    message = str(info.value.code)
    assert message.startswith("hoi: error: ") and "\n" not in message, message
    return message


@pytest.fixture(scope="module")
def run2(tmp_path_factory) -> Path:
    """A finished 1-iteration run with two collector workers."""
    run = tmp_path_factory.mktemp("run2") / "run"
    r = hoi("train", "dgrasp", "--run-dir", str(run), "--iterations", "1", *TWO_WORKERS, cwd=run.parent)
    assert r.returncode == 0, r.stderr
    return run


def copy_run(run: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(run, tmp_path / "run"))


def iteration(run: Path) -> int:
    import torch
    return torch.load(run / "checkpoint.pt", weights_only=False)["iteration"]


# ----------------------------------------------------------------------------- hoi train: hangs

@pytest.mark.slow
def test_resume_at_or_below_the_checkpoint_exits_without_work(run2, tmp_path):
    run = copy_run(run2, tmp_path)
    before = (run / "checkpoint.pt").read_bytes(), (run / "config.json").read_text()
    r = hoi("train", "dgrasp", "--run-dir", str(run), "--resume", "--iterations", "1", cwd=tmp_path, timeout=HANG)
    assert r.returncode == 0, r.stderr
    assert "already holds iteration 1" in r.stdout and "nothing to train" in r.stdout
    assert ((run / "checkpoint.pt").read_bytes(), (run / "config.json").read_text()) == before


@pytest.mark.slow
def test_unwritable_run_dir_on_resume_is_one_line_and_exits(run2, tmp_path):
    """config.json cannot be written (a folder in its place): before, the workers were already
    running, the traceback came and the command never exited."""
    run = copy_run(run2, tmp_path)
    (run / "config.json").unlink()
    (run / "config.json").mkdir()
    r = hoi("train", "dgrasp", "--run-dir", str(run), "--resume", "--iterations", "2", "--quiet", cwd=tmp_path,
            timeout=HANG)
    assert r.returncode == 1 and r.stderr.strip().splitlines() == [r.stderr.strip()], r.stderr
    assert r.stderr.startswith("hoi: error: ") and "config.json" in r.stderr
    assert iteration(run) == 1


@pytest.mark.slow
def test_disk_full_while_checkpointing_keeps_the_checkpoint_and_exits(run2, tmp_path):
    """torch.save fails with ENOSPC at iteration 2, while both workers run: one line naming the
    problem and the iteration the (intact) checkpoint holds; the command exits."""
    run = copy_run(run2, tmp_path)
    argv = ["train", "dgrasp", "--run-dir", str(run), "--resume", "--iterations", "3", "--quiet"]
    code = ("import errno, os, sys, torch\n"
            "def full(*a, **k): raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))\n"
            "torch.save = full\n"
            "from hoi_agents.cli import main\n"
            f"main({argv!r})\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=HANG,
                       env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")})
    assert r.returncode == 1, r.stderr
    assert r.stderr.strip() == (f"hoi: error: [Errno 28] No space left on device; "
                                f"{run / 'checkpoint.pt'} holds iteration 1; continue with --resume")
    assert iteration(run) == 1 and sorted(p.name for p in run.glob(".*")) == []  # no temporary file left


def test_no_torch_tells_how_to_install(tmp_path):
    code = ("import sys; sys.modules['torch'] = None\n"
            f"from hoi_agents.cli import main; main(['train', 'dgrasp', '--run-dir', {str(tmp_path / 'r')!r}])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=HANG)
    assert r.returncode == 1 and 'pip install "hoi-gym[agents]"' in r.stderr and "torch" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "r").exists()


# ----------------------------------------------------------------------------- hoi train: refused flags

@pytest.mark.parametrize("flags, named", [
    (["--ppo.gamma", "1.5"], "--ppo.gamma must be in (0, 1], got 1.5"),
    (["--ppo.gamma", "0"], "--ppo.gamma must be in (0, 1]"),
    (["--ppo.gamma", "nan"], "--ppo.gamma"),
    (["--ppo.lr", "0"], "--ppo.lr must be positive"),
    (["--ppo.clip", "-0.2"], "--ppo.clip must be positive"),
    (["--ppo.lmbda", "1.1"], "--ppo.lmbda must be in [0, 1]"),
    (["--ppo.hidden"], "--ppo.hidden needs one or more positive layer sizes"),
    (["--ppo.hidden", "64", "0"], "--ppo.hidden"),
    (["--ppo.min-std", "2"], "--ppo.min-std must be positive and at most ppo.init_std"),
    (["--ppo.minibatches", "0"], "--ppo.minibatches"),
    (["--ppo.reward-scale", "0"], "--ppo.reward-scale"),
    (["--env.max-episode-steps", "-1"], "--env.max-episode-steps"),
    (["--backend", "slurm"], "--backend must be local or ray"),
    (["--workers", "0"], "--workers must be positive"),
    (["--env.start-pose", "label"], "--env.start-pose must be one of ('pregrasp', 'open'), got 'label'"),
    (["--env.reward-weights.pose", "-1"], "--env.reward-weights.pose must be >= 0, got -1.0"),  # hoi_gym's checks
    (["--env.grasp-steps", "30"], "--env.grasp-steps is not an option of HOI/DGrasp-v0, the env this run trains on"),
    (["--env.flat", "true", "--env.episode-steps", "100"], "--env.episode-steps is not an option of HOI/DGraspMotion-v0"),
    # accepted by the config, refused by the env (one line, before any worker starts)
    (["--env.gym-id", "NoSuchEnv-v0"], "NoSuchEnv"),
    (["--env.objects", "ycb/no_such_object"], "ycb/no_such_object"),
    (["--env.collection", "nope"], "collection 'nope'"),
])
def test_values_outside_their_domain_are_named(tmp_path, flags, named):
    run = tmp_path / "run"
    assert named in error(["train", "dgrasp", "--run-dir", str(run), *flags])
    assert not run.exists()  # refused before any work


def test_invalid_run_dirs(tmp_path):
    afile = tmp_path / "file"
    afile.write_text("keep me")
    assert "is a file" in error(["train", "dgrasp", "--run-dir", str(afile), *TINY])
    message = error(["train", "dgrasp", "--run-dir", str(afile / "run"), *TINY])
    assert "--run-dir" in message and "not a writable folder" in message
    assert afile.read_text() == "keep me"


def test_resume_refuses_flags_that_change_the_run(run2):
    before = (run2 / "checkpoint.pt").read_bytes()
    message = error(["train", "dgrasp", "--run-dir", str(run2), "--resume", "--iterations", "5",
                     "--workers", "1", "--ppo.gamma", "0.9", "--env.objects", "ycb/006_mustard_bottle"])
    assert "--workers 1 (the run's: 2)" in message and "--ppo.gamma 0.9 (the run's: 0.996)" in message
    assert "--env.objects ycb/006_mustard_bottle (the run's: ycb/025_mug)" in message
    assert "--iterations" not in message.split("would change them")[1]  # the one setting meant to change
    assert (run2 / "checkpoint.pt").read_bytes() == before


# ----------------------------------------------------------------------------- hoi eval

@pytest.fixture
def no_evaluation(monkeypatch):
    """Evaluating at all fails the test: the checks must come first."""
    import hoi_agents.evaluate as ev

    def evaluated(*a, **k):
        raise AssertionError("evaluation started before the inputs were checked")
    monkeypatch.setattr(ev, "evaluate", evaluated)
    monkeypatch.setattr(ev, "evaluate_motion", evaluated)


def test_eval_checks_its_inputs_before_evaluating(tmp_path, no_evaluation):
    base = ["eval", "dgrasp", "--splits", "test", "--out", str(tmp_path / "table")]
    assert "--limit must be positive, got 0" in error([*base, "--limit", "0"])
    assert "--limit must be positive, got -1" in error([*base, "--limit", "-1"])
    assert "--goals must be positive, got 0" in error([*base, "--motion", "--goals", "0"])
    assert "no results file" in error([*base, "--compare", str(tmp_path / "missing.json")])
    garbage = tmp_path / "garbage.json"
    garbage.write_text("{not json")
    assert f"{garbage} is not a results JSON" in error([*base, "--compare", str(garbage)])
    garbage.write_text('{"rows": []}')
    assert "is not a results JSON" in error([*base, "--compare", str(garbage)])
    afile = tmp_path / "file"
    afile.write_text("")
    assert f"--out {afile / 'table'}: {afile} is not a writable folder" in error(
        ["eval", "dgrasp", "--splits", "test", "--out", str(afile / "table")])
    (tmp_path / "dir.json").mkdir()
    assert "is a folder" in error(["eval", "dgrasp", "--splits", "test", "--out", str(tmp_path / "dir")])
    assert "no checkpoint" in error([*base, "--policy", str(tmp_path / "missing.pt")])
    assert "not a readable hoi-agents checkpoint" in error([*base, "--policy", str(garbage)])
    assert not (tmp_path / "table.json").exists()


def test_eval_checks_the_flat_policy_first(run2, tmp_path, no_evaluation):
    base = ["eval", "dgrasp", "--policy", str(run2 / "checkpoint.pt"), "--splits", "test", "--out", str(tmp_path / "t")]
    assert "--flat-policy adds a row to the motion table: it needs --motion" in error(
        [*base, "--flat-policy", str(run2 / "checkpoint.pt")])
    assert "is not a Flat-RL policy" in error([*base, "--motion", "--flat-policy", str(run2 / "checkpoint.pt")])
    assert f"--flat-policy {tmp_path / 'missing.pt'}: no checkpoint" in error(
        [*base, "--motion", "--flat-policy", str(tmp_path / "missing.pt")])
    assert f"--flat-policy {tmp_path}: no checkpoint" in error([*base, "--motion", "--flat-policy", str(tmp_path)])
    assert "is not a Flat-RL policy" in error([*base, "--motion", "--flat-policy", str(run2)])  # a run's folder
    assert not (tmp_path / "t.json").exists()


def test_eval_without_out_writes_beside_the_run_not_into_results(run2, tmp_path):
    from hoi_agents.evaluate import default_out

    assert default_out(run2 / "checkpoint.pt") == run2 / "dgrasp_eval"
    assert default_out("bundled") == Path("out/dgrasp_eval_bundled")
    assert default_out("exported/policy.pt") == Path("out/dgrasp_eval_policy")
    run = copy_run(run2, tmp_path)
    cli.main(["eval", "dgrasp", "--policy", str(run / "checkpoint.pt"), "--splits", "test", "--limit", "1"])
    result = json.loads((run / "dgrasp_eval.json").read_text())
    assert result["results"]["Ours (PPO)"]["test"]["episodes"] == 1 and (run / "dgrasp_eval.md").is_file()


# ----------------------------------------------------------------------------- hoi plot

@pytest.mark.parametrize("text, named", [
    ("", "has no rows yet"),
    ("iteration,frames\n1,10\n", "no column episode_return"),
    ("\x00garbage\nx\n", "is not a progress.csv of hoi train: no column frames"),
])
def test_plot_names_a_malformed_progress_csv(tmp_path, text, named):
    (tmp_path / "progress.csv").write_text(text)
    assert named in error(["plot", str(tmp_path)])


def test_plot_names_the_bad_line(run2, tmp_path):
    run = copy_run(run2, tmp_path)
    lines = (run / "progress.csv").read_text().splitlines()
    values = lines[1].split(",")
    (run / "progress.csv").write_text("\n".join([*lines, ",".join(["2", "oops", *values[2:]])]))
    assert "progress.csv line 3: column 'frames' holds 'oops', not a number" in error(["plot", str(run)])
    (run / "progress.csv").write_text("\n".join([*lines, "2,40"]))  # a short row (killed mid-write)
    assert "progress.csv line 3: column" in error(["plot", str(run)])
    assert not (run / "curves.png").exists()


def test_unexpected_errors_keep_their_traceback(monkeypatch, tmp_path):
    import hoi_agents.plot

    def bug(*a, **k):
        raise RuntimeError("a bug")
    monkeypatch.setattr(hoi_agents.plot, "plot_progress", bug)
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["plot", str(tmp_path)])


@pytest.mark.parametrize("flags, named", [
    (["--size", "0", "360"], "--size 0 360"),
    (["--size", "4000", "360"], "width must be in 1..1280"),
    (["--window", "0"], "--window must be positive"),
])
def test_demo_refuses_bad_sizes_before_any_work(flags, named, capsys):
    from hoi_agents import demo

    with pytest.raises(SystemExit) as exit_info:
        demo.main([*flags, "--out", "/nonexistent/never-written"])
    assert exit_info.value.code == 2 and named in capsys.readouterr().err


def test_eval_handover_checks_its_inputs_before_any_episode(tmp_path):
    assert "--limit must be positive" in error(["eval", "handover", "--limit", "0"])
    (tmp_path / "table.json").mkdir()
    assert "is a folder" in error(["eval", "handover", "--out", str(tmp_path / "table")])
    assert "--policy oracle: neither expert, expert-no-hand, bundled nor a checkpoint file" in error(
        ["eval", "handover", "--policy", "oracle"])
    (tmp_path / "not.pt").write_text("no checkpoint")
    assert "not a readable hoi-agents checkpoint" in error(["eval", "handover", "--policy", str(tmp_path / "not.pt")])
    assert "--torch-threads must be positive, got 0" in error(
        ["eval", "handover", "--policy", str(tmp_path / "not.pt"), "--torch-threads", "0"])
    assert "--scenes [40]: the s0 test subset has scenes 0-33" in error(["eval", "handover", "--scenes", "2", "40"])
    assert "--mislabel-parts [7, -1]: each must be in [0, 6]" in error(
        ["eval", "handover", "--mislabel-parts", "0", "7", "-1"])
    assert "--depth-noise must be >= 0, got -0.5" in error(["eval", "handover", "--depth-noise", "-0.5"])
    assert "--algo ppo does not train handover; its algorithms: td3bc" in error(
        ["train", "handover", "--algo", "ppo", "--run-dir", str(tmp_path)])
    assert "--preset sets a new run's defaults" in error(
        ["train", "handover", "--preset", "spec", "--resume", "--run-dir", str(tmp_path)])
