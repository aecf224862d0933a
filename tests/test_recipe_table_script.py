"""scripts/recipe_table.py's bookkeeping: a run's training cost and its refusal of bad --runs."""

import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "recipe_table.py"


@pytest.fixture()
def script():
    spec = importlib.util.spec_from_file_location("recipe_table", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_training_cost_sums_collection_and_updates(script, tmp_path):
    (tmp_path / "progress.csv").write_text("iteration,frames,collect_s,update_s\n1,100,1800,0\n2,200,1700,100\n")
    assert script.training_cost(tmp_path) == {"iterations": 2, "frames": 200, "hours": 1.0}


@pytest.mark.parametrize("argv, message", [
    (["--runs", "no-equals-sign"], "expected NAME=RUN_DIR"),
    (["--runs", "a={tmp}"], "expected NAME=RUN_DIR with a checkpoint.pt"),
])
def test_bad_runs_are_refused_before_any_work(script, tmp_path, monkeypatch, argv, message):
    monkeypatch.setattr(sys, "argv", ["recipe_table.py", *[a.format(tmp=tmp_path) for a in argv]])
    with pytest.raises(SystemExit, match=message):
        script.main()


def test_seeds_below_one_are_refused_before_any_work(script, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["recipe_table.py", "--runs", "a=b", "--seeds", "0"])
    with pytest.raises(SystemExit, match="--seeds must be positive"):
        script.main()
