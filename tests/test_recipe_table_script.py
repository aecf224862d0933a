"""scripts/recipe_table.py: a run's training cost, its refusal of bad --runs, the per-object table."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from hoi_agents import checkpoint
from hoi_agents.policy import save_run
from hoi_gym.grasps import load_reference_set, save_references
from test_agents_cli import TINY, hoi

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "recipe_table.py"


@pytest.fixture()
def script():
    spec = importlib.util.spec_from_file_location("recipe_table", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_training_cost_sums_a_warm_start_collection_and_updates_to_the_checkpoint(script, tmp_path):
    (tmp_path / "progress.csv").write_text("iteration,frames,episode_return,collect_s,update_s\n"
                                           "1,100,0,1800,0\n2,200,0,1700,100\n3,300,0,3600,0\n")
    checkpoint.save_atomic({"config": {}, "iteration": 2, "frames": 200, "warm_start_s": 1800.0}, tmp_path / "checkpoint.pt")
    assert script.training_cost(tmp_path) == {"iterations": 2, "frames": 200, "hours": 1.5, "warm_start_h": 0.5}


@pytest.mark.parametrize("argv, message", [
    (["--runs", "no-equals-sign"], "expected NAME=RUN_DIR"),
    (["--runs", "a={tmp}"], r"expected NAME=RUN_DIR with a checkpoint.pt \(or a saved run's policy.pt\)"),
])
def test_bad_runs_are_refused_before_any_work(script, tmp_path, monkeypatch, argv, message):
    monkeypatch.setattr(sys, "argv", ["recipe_table.py", *[a.format(tmp=tmp_path) for a in argv]])
    with pytest.raises(SystemExit, match=message):
        script.main()


def test_keep_takes_the_rows_of_the_other_reference_sets_and_refuses_other_seeds(script, tmp_path, monkeypatch):
    row = {"train": {"success": 0.5}, "test": {"success": 0.25}}
    cost = {"iterations": 3, "frames": 30, "hours": 0.1, "warm_start_h": 0.0}
    table = {"meta": {"runs": [["a: PPO", "runs/a"], ["b: PPO", "runs/b"]], "training": {"a: PPO": cost, "b: PPO": cost},
                      "reference_sets": {"a": {"side": "right"}, "b": {"side": "left"}}, "seeds": 5, "commands": ["one"]},
             "results": {"a: PPO": row, "a: Label+PD": row, "b: PPO": row, "b: Label+PD": row}}
    out = tmp_path / "table"
    out.with_suffix(".json").write_text(json.dumps(table))
    kept = script.kept_table(script.read_table(out, 5), {"a"})
    assert list(kept["rows"]) == ["b: PPO", "b: Label+PD"] and list(kept["training"]) == ["b: PPO"]
    assert kept["runs"] == [["b: PPO", "runs/b"]] and kept["sets"] == {"b": {"side": "left"}} and kept["commands"] == ["one"]
    with pytest.raises(SystemExit, match="made with --seeds 5, not 1"):
        script.read_table(out, 1)
    one = {"meta": {**table["meta"], "runs": [["PPO", "runs/c"]], "training": {"PPO": cost}, "reference_sets": {"c": {}}},
           "results": {"PPO": row, "Label+PD": row}}  # a one-set table names its rows without the set
    out.with_suffix(".json").write_text(json.dumps(one))
    assert list(script.kept_table(script.read_table(out, 5), {"a"})["rows"]) == ["c: PPO", "c: Label+PD"]
    older = {"meta": {"command": "x", "seeds": 5, "side": "right"}, "results": {}}  # before reference_sets
    for text in ("{", json.dumps(older)):
        out.with_suffix(".json").write_text(text)
        with pytest.raises(SystemExit, match="cannot read the table"):
            script.read_table(out, 5)
    monkeypatch.setattr(sys, "argv", ["recipe_table.py", "--runs", f"a={tmp_path}", "--keep", "--out", str(tmp_path / "x")])
    (tmp_path / "policy.pt").write_bytes(b"")
    with pytest.raises(SystemExit, match="no table .*x.json to keep rows of"):
        script.main()


def test_seeds_below_one_are_refused_before_any_work(script, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["recipe_table.py", "--runs", "a=b", "--seeds", "0"])
    with pytest.raises(SystemExit, match="--seeds must be positive"):
        script.main()


@pytest.mark.slow
def test_runs_on_two_objects_make_a_per_object_table(script, tmp_path, monkeypatch):
    refs = load_reference_set("ycb", "right", "all")
    runs = []
    for name in ("ycb/025_mug", "ycb/011_banana"):
        file = tmp_path / f"{name.split('/')[-1]}.npz"
        save_references(file, [r for r in refs if r.object_name == name][:2], splits=["train", "test"])
        run = tmp_path / file.stem
        r = hoi("train", "dgrasp", "--run-dir", str(run), "--iterations", "1", "--quiet", "--env.reference-file",
                str(file), *TINY[2:], cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        runs.append(f"PPO={run}")
    out = tmp_path / "table"
    monkeypatch.setattr(sys, "argv", ["recipe_table.py", "--runs", *runs, "--workers", "1", "--out", str(out)])
    script.main()
    result = json.loads(out.with_suffix(".json").read_text())
    assert list(result["results"]) == [f"{obj}: {row}" for obj in ("025_mug", "011_banana")
                                       for row in ("PPO", "Label+PD", "Scripted approach+close")]
    assert all(r[split]["episodes"] == 1 for r in result["results"].values() for split in ("train", "test"))
    assert result["meta"]["training"]["011_banana: PPO"]["frames"] == 10
    assert result["meta"]["reference_sets"]["025_mug"]["references"] == {"train": 1, "test": 1}
    table = out.with_suffix(".md").read_text()
    assert "test: Contact ratio" in table and "- 025_mug: PPO: 10 frames, 1 iterations" in table
    saved = save_run(tmp_path / "025_mug", tmp_path / "saved" / "025_mug")  # what git keeps of the run
    monkeypatch.setattr(sys, "argv", ["recipe_table.py", "--runs", f"PPO={saved}", "--workers", "1", "--keep",
                                      "--out", str(out)])
    script.main()
    again = json.loads(out.with_suffix(".json").read_text())
    assert list(again["results"]) == [f"{obj}: {row}" for obj in ("011_banana", "025_mug")
                                      for row in ("PPO", "Label+PD", "Scripted approach+close")]
    assert {k: again["results"][k] for k in result["results"]} == result["results"]  # the mug's measured again alike
    assert again["meta"]["runs"] == [["011_banana: PPO", runs[1].partition("=")[2]], ["025_mug: PPO", str(saved)]]
    assert again["meta"]["training"] == result["meta"]["training"] and len(again["meta"]["commands"]) == 2
    monkeypatch.setattr(sys, "argv", ["recipe_table.py", "--runs", runs[0], runs[0], "--out", str(out)])
    with pytest.raises(SystemExit, match="two runs named 'PPO' on the references of 025_mug"):
        script.main()
    other = tmp_path / "other" / "025_mug.npz"  # other references, a file of the same name
    other.parent.mkdir()
    save_references(other, [r for r in refs if r.object_name == "ycb/025_mug"][2:4], splits=["train", "test"])
    r = hoi("train", "dgrasp", "--run-dir", str(tmp_path / "other_run"), "--iterations", "1", "--quiet",
            "--env.reference-file", str(other), *TINY[2:], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    monkeypatch.setattr(sys, "argv", ["recipe_table.py", "--runs", runs[0], f"PPO={tmp_path / 'other_run'}"])
    with pytest.raises(SystemExit, match="whose references are also named '025_mug'"):
        script.main()
