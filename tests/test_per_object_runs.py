"""scripts/per_object_runs.py: every run's ``hoi train`` arguments parse into the config it names."""

import importlib.util
import subprocess
from pathlib import Path

import pytest

from hoi_agents import checkpoint, registry
from hoi_agents.cli import config_from_args, parser
from hoi_agents.config import DGraspTask

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "per_object_runs.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("per_object_runs", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def config_of(argv):
    args = parser("ppo").parse_args(argv)
    return config_from_args(args, base=registry.run_config(registry.TASKS["dgrasp"], registry.ALGORITHMS["ppo"],
                                                           args.preset))


def test_each_ablation_switches_off_its_part_and_nothing_else(script, tmp_path):
    base = None
    for name, obj, flags in script.runs_of("ablations", "ycb/036_wood_block"):
        cfg = config_of(script.train_argv(tmp_path / script.folder_name(name, obj), obj, flags, 2_100_000, 2, 18))
        assert cfg.env.objects == ("ycb/036_wood_block",) and cfg.env.stratified  # the reference preset
        assert cfg.workers * cfg.envs_per_worker == 36 and cfg.iterations == 300  # 2.1 M frames / (36 x 195)
        env = (cfg.env.contact_reward, cfg.env.goal_space, cfg.env.features == "dgrasp", cfg.env.wrist_guidance)
        if name == "SPEC PPO":
            base = env
            assert env == (True, True, True, True)
        else:
            assert sum(a != b for a, b in zip(env, base)) == 1, name
    names = [script.folder_name(n, o) for n, o, _ in script.runs_of("ablations", "ycb/036_wood_block")]
    assert len(set(names)) == 5 and names[0] == "036_wood_block"


def test_a_run_with_a_checkpoint_is_continued_and_odd_workers_are_refused(script, tmp_path):
    run = tmp_path / "mug"
    run.mkdir()
    (run / "checkpoint.pt").write_bytes(b"")
    argv = script.train_argv(run, "ycb/025_mug", (), 4_350_000, 1, 18)
    assert argv[argv.index("--iterations") + 1] == "620" and "--resume" in argv and "--preset" not in argv
    assert argv[argv.index("--env.objects") + 1] == "ycb/025_mug"  # hoi train --resume refuses another run's folder
    with pytest.raises(ValueError, match="--workers 5 does not divide ycb/025_mug's 36 envs"):
        script.train_argv(tmp_path / "x", "ycb/025_mug", (), 4_350_000, 5, 18)
    assert [o for _, o, _ in script.runs_of("objects", "")] == list(script.OBJECTS)


def test_a_run_saved_at_the_budget_is_not_trained_again(script, tmp_path, monkeypatch):
    assert script.budget_iterations(4_350_000, 18) == 620 and script.saved_iterations(tmp_path) == 0
    out, names = tmp_path / "table", [script.folder_name(n, o) for n, o, _ in script.runs_of("objects", "")]
    budgets = [script.budget_iterations(4_350_000, len(DGraspTask(objects=(o,)).references("train")))
               for _, o, _ in script.runs_of("objects", "")]
    for name, iterations in zip(names, [*budgets[:-1], budgets[-1] - 1]):  # each at its budget, the last one short
        (tmp_path / "table_runs" / name).mkdir(parents=True)
        checkpoint.save_atomic({"config": {}, "iteration": iterations}, tmp_path / "table_runs" / name / "policy.pt")
    trained, saved, tables = [], [], []
    monkeypatch.setattr(script, "hoi", trained.append)
    monkeypatch.setattr(script, "save_run", lambda run, kept: saved.append((run.name, kept.name)))
    monkeypatch.setattr(script.subprocess, "run", lambda argv, check: tables.append(argv))
    monkeypatch.setattr("sys.argv", ["per_object_runs.py", "objects", "--runs", str(tmp_path / "runs"), "--out", str(out)])
    script.main()
    assert len(trained) == 1 and trained[0][trained[0].index("--env.objects") + 1] == "ycb/005_tomato_soup_can"
    assert saved == [(names[-1], names[-1])]
    assert [a for a in tables[0] if "=" in a] == [f"SPEC PPO={tmp_path / 'table_runs' / n}" for n in names]


def test_only_names_runs_of_the_set(script, monkeypatch, capsys):
    monkeypatch.setattr("sys.argv", ["per_object_runs.py", "objects", "--only", "025_mug", "--runs", "unused"])
    with pytest.raises(SystemExit):
        script.main()
    assert "--only ['025_mug']: not runs of the set 'objects' (006_mustard_bottle, " in capsys.readouterr().err


def test_a_parked_run_is_continued_on_a_fresh_machine_and_dropped_once_saved(script, tmp_path, monkeypatch):
    runs, out, name = tmp_path / "runs", tmp_path / "table", "036_wood_block_without_feature_layer"
    run, parked = runs / "ablations" / name, tmp_path / "table_parked" / name
    run.mkdir(parents=True)
    checkpoint.save_atomic({"config": {}, "iteration": 300}, run / "checkpoint.pt")
    (run / "progress.csv").write_text("iteration\n300\n")
    trained, tables = [], []
    monkeypatch.setattr(script, "hoi", trained.append)
    monkeypatch.setattr(script.subprocess, "run", lambda argv, check: tables.append(argv))
    argv = ["per_object_runs.py", "ablations", "--only", name, "--runs", str(runs), "--out", str(out)]
    monkeypatch.setattr("sys.argv", [*argv, "--park"])
    script.main()
    assert sorted(p.name for p in parked.iterdir()) == ["checkpoint.pt", "progress.csv"]  # no config.json in run
    assert not trained and not tables
    for path in run.iterdir():  # a fresh machine: runs/ is gone
        path.unlink()
    saved = []

    def save_run(run_dir, kept):  # the resumed run reached the budget
        assert checkpoint.load(run_dir / "checkpoint.pt")["iteration"] == 300  # it continued the parked one
        saved.append(kept.name)

    monkeypatch.setattr(script, "save_run", save_run)
    monkeypatch.setattr("sys.argv", argv)
    script.main()
    assert len(trained) == 1 and "--resume" in trained[0] and saved == [name]
    assert (run / "progress.csv").read_text() == "iteration\n300\n" and not parked.exists()


def test_parking_keeps_the_run_further_along_and_refuses_a_parked_copy_without_checkpoint(script, tmp_path,
                                                                                          monkeypatch, capsys):
    runs, out, name = tmp_path / "runs", tmp_path / "table", "036_wood_block_without_feature_layer"
    run, parked = runs / "ablations" / name, tmp_path / "table_parked" / name
    for folder, iteration in ((run, 100), (parked, 300)):
        folder.mkdir(parents=True)
        checkpoint.save_atomic({"config": {}, "iteration": iteration}, folder / "checkpoint.pt")
    (parked / "config.json").write_text("{}")
    argv = ["per_object_runs.py", "ablations", "--only", name, "--runs", str(runs), "--out", str(out)]
    monkeypatch.setattr("sys.argv", [*argv, "--park"])
    script.main()  # the parked copy is further along: kept
    assert "nothing to park" in capsys.readouterr().out and script.iteration_of(parked) == 300
    trained = []
    monkeypatch.setattr(script, "hoi", trained.append)
    monkeypatch.setattr(script, "save_run", lambda run_dir, kept: None)
    monkeypatch.setattr(script.subprocess, "run", lambda argv, check: None)
    monkeypatch.setattr("sys.argv", argv)
    script.main()  # ... and continued: its files replace the run folder's
    assert script.iteration_of(run) == 300 and (run / "config.json").is_file() and len(trained) == 1
    parked.mkdir(parents=True)
    (parked / "progress.csv").write_text("iteration\n")  # its checkpoint lost (e.g. git-ignored)
    with pytest.raises(SystemExit):
        script.main()
    assert f"{parked} holds no checkpoint.pt" in capsys.readouterr().err


def test_git_keeps_a_parked_checkpoint(script):
    repo = SCRIPT.parents[1]
    if not (repo / ".git").exists():
        pytest.skip("not a git checkout")
    ignored = subprocess.run(["git", "check-ignore", "-q", "results/dgrasp_ablations_parked/x/checkpoint.pt"], cwd=repo)
    assert ignored.returncode == 1  # 1: not ignored (0 would be ignored)
