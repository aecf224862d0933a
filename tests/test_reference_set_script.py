"""scripts/generate_reference_set.py's bookkeeping: finished chunks survive failing seeds and kills."""

import importlib.util
import zlib
from pathlib import Path

import pytest

from hoi_gym.grasps import load_reference_set, load_references
from hoi_gym.grasps.reference_sets import AIMED_HOLD_SLIP
import pinned

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "generate_reference_set.py"
NAME = "ycb/061_foam_brick"


@pytest.fixture()
def script(monkeypatch):
    """The script as a module, its generator replaced by bundled references that fail on the
    seeds in ``fail`` and raise KeyboardInterrupt on ``kill``; ``calls`` records the seeds asked."""
    spec = importlib.util.spec_from_file_location("generate_reference_set", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    stock = [r.replace(quality={**r.quality, "table": 1.0})  # as if all were found on the table: no note
             for r in load_reference_set("ycb", "right", "all") if r.object_name == NAME]
    base = zlib.crc32(f"{NAME}/right".encode())
    module.fail, module.kill, module.calls = set(), set(), []

    def fake_chunk(obj, side, k, seed, reach_seeds=1):
        module.calls.append(seed - base)
        if seed - base in module.kill:
            raise KeyboardInterrupt
        if seed - base in module.fail:
            return None
        return [stock[(seed - base + i) % len(stock)] for i in range(k)]

    monkeypatch.setattr(module, "_chunk", fake_chunk)
    return module


def test_failing_seeds_are_skipped_and_kills_lose_no_finished_chunk(script, tmp_path):
    out = tmp_path / "brick.npz"
    script.fail, script.kill = {2, 3, 4, 5, 6}, {8}  # five failing seeds in a row used to end the run
    with pytest.raises(KeyboardInterrupt):
        script._job(NAME, "right", 7, out)
    partial = tmp_path / "brick.partial.npz"
    assert not out.exists() and len(load_references(partial)) == 4  # seeds 1 and 7, two each
    script.kill, script.calls = set(), []
    assert script._job(NAME, "right", 7, out) == ""
    assert script.calls == [8, 9]  # continued after the last saved seed
    refs = load_references(out)
    assert len(refs) == 7 and [r.quality["seed"] for r in refs][-1] > 0 and not partial.exists()


def test_a_set_that_runs_out_of_seeds_ends_short_with_a_note(script, tmp_path):
    script.fail = set(range(2, 1000))
    note = script._job(NAME, "right", 3, tmp_path / "short.npz")
    assert "only 2 of 3 references" in note and len(load_references(tmp_path / "short.npz")) == 2
    assert max(script.calls) == script.SEEDS_PER_REFERENCE * 3


def test_chunks_keep_only_references_the_scripted_controller_holds(monkeypatch):
    spec = importlib.util.spec_from_file_location("generate_reference_set", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    bowl, brick = pinned.bowl(), pinned.chef_can()  # held from its start (test_evaluation), not held
    monkeypatch.setattr(module, "generate", lambda obj, side, n, seed, config=None: [bowl, brick][:n])
    asked = []

    def holds(ref, seeds=(0,), asset=None):  # the bowl from 2 of 3 starts, the brick from 1 of 3
        asked.append(seeds)
        return (2 / 3 if ref is bowl else 1 / 3) if len(seeds) == 3 else float(ref is bowl)

    monkeypatch.setattr(module, "scripted_holds", holds)
    assert module._chunk(None, "right", 2, 0) == [bowl] and asked == [(0,), (0,)]
    assert module._chunk(None, "right", 2, 0, reach_seeds=0) == [bowl, brick]
    assert module._chunk(None, "right", 2, 0, reach_seeds=3) == [bowl] and asked[-1] == (0, 1, 2)  # a majority


def test_a_short_table_chunk_falls_through_to_the_table_free_call(monkeypatch, recwarn):
    """generate returns a short list with a ShortfallWarning instead of raising: _chunk keeps what
    the table call found, asks the table-free call for the rest, and keeps the warning quiet."""
    import warnings

    from hoi_gym.synthesis import ShortfallWarning

    spec = importlib.util.spec_from_file_location("generate_reference_set", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    stock = load_reference_set("ycb", "right", "train")[:4]
    found = {True: 1, False: 2}  # references each call finds (table, table-free)
    calls = []

    def fake_generate(obj, side, n, seed, config=None):
        table = config is None or config.table
        calls.append((table, n))
        refs = stock[:min(n, found[table])] if table else stock[2:2 + min(n, found[table])]
        if len(refs) < n:
            warnings.warn(ShortfallWarning(f"generate: {len(refs)} of {n} references"))
        return refs

    monkeypatch.setattr(module, "generate", fake_generate)
    assert module._chunk(None, "right", 2, 0, reach_seeds=0) == [stock[0], stock[2]]
    assert calls == [(True, 2), (False, 1)] and not recwarn.list
    found[True], calls[:] = 2, []
    assert module._chunk(None, "right", 2, 0, reach_seeds=0) == stock[:2] and calls == [(True, 2)]
    found[True] = found[False] = 0
    assert module._chunk(None, "right", 2, 0, reach_seeds=0) is None and not recwarn.list


def test_a_short_set_keeps_its_share_of_test_references(script):
    """A full set splits as asked; a short one keeps the test share, so no object misses the test split."""
    assert script.train_count(26, 20, 6) == 20 and script.train_count(30, 20, 6) == 20
    assert script.train_count(8, 20, 6) == 6  # the left power drill's 8: 6 train, 2 test
    assert script.train_count(2, 20, 6) == 1 and script.train_count(1, 20, 6) == 1
    assert script.train_count(1, 0, 4) == 0 and script.train_count(3, 0, 4) == 0  # a test-only set
    assert script.train_count(3, 4, 0) == 3 and script.train_count(10, 20, 0) == 10  # a train-only set


def test_other_objects_need_their_own_output_and_known_names(script, monkeypatch, tmp_path, capsys):
    """``--objects`` never rewrites the bundled sets, and a misspelt object fails before any work."""
    work = tmp_path / "work"
    for argv, message in ((["--objects", "procedural/0/1"], "name its file stem with --out"),
                          (["--objects", "ycb/999_nothing", "--out", str(tmp_path / "x")], "ycb/999_nothing"),
                          (["--objects", "box.obj", "--out", str(tmp_path / "x")], "expected a name of"),
                          (["--train", "0", "--test", "0"], "ask for at least one reference")):
        monkeypatch.setattr("sys.argv", ["generate_reference_set.py", *argv, "--work", str(work)])
        with pytest.raises((SystemExit, ValueError), match=None) as caught:
            script.main()
        assert message in (str(caught.value) + capsys.readouterr().err)
    assert not work.exists()


def test_the_articulated_table_free_call_drops_the_grasps_the_table_call_found(monkeypatch, recwarn):
    """scripts/generate_articulated_references.py: the table-free call of a seed redraws the table
    call's placements and re-finds its grasps (to within rounding): it is asked for all k and its
    repeats are dropped, so no grasp is kept twice."""
    import warnings

    from hoi_gym.synthesis import GeneratorConfig, ShortfallWarning

    path = SCRIPT.with_name("generate_articulated_references.py")
    spec = importlib.util.spec_from_file_location("generate_articulated_references", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    grasps = [r for r in load_reference_set("arctic", "right", "all") if r.kind == "grasp"]
    stock = [next(r for r in grasps if r.object_name == name) for name in ("arctic/ketchup", "arctic/phone")]
    repeat = stock[0].replace(wrist_pos=stock[0].wrist_pos + 0.5 * module.REPEAT)
    calls = []

    def fake_generate(asset, side, kind, n, seed, part=None, angle=None, config=None, aim=None):
        calls.append((config.table, n, aim))
        refs = [stock[0]] if config.table else [repeat, stock[1]]
        if len(refs) < n:
            warnings.warn(ShortfallWarning(f"generate: {len(refs)} of {n} references"))
        return refs[:n]

    monkeypatch.setattr(module, "generate_articulated", fake_generate)
    aim = (0.0, 0.0, 0.1)
    assert module._chunk(None, "right", "grasp", "base", None, 2, 0, GeneratorConfig(), aim) == stock
    assert calls == [(True, 2, aim), (False, 2, aim)] and not recwarn.list


def test_the_articulated_script_refuses_unknown_objects_and_marks_aimed_work_files(monkeypatch, capsys, tmp_path):
    """A misspelt --objects fails before any work (it used to select nothing, silently); an aimed
    set's work file, or one made with a finite hold-test limit (every bundled grasp set's, so that
    none drops its object), is named apart from the others, so a stale one is not reused for it."""
    path = SCRIPT.with_name("generate_articulated_references.py")
    spec = importlib.util.spec_from_file_location("generate_articulated_references", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr("sys.argv", ["x", "--bundled", "--objects", "arctic/mxier", "--work", str(tmp_path / "w")])
    with pytest.raises(SystemExit):
        module.main()
    assert "--objects ['arctic/mxier']: not ARCTIC stand-ins" in capsys.readouterr().err and not (tmp_path / "w").exists()
    slips = {(name, kind, bundled): module._hold_slip(name, kind, bundled) for name in ("arctic/mixer", "arctic/phone")
             for kind in ("grasp", "articulate") for bundled in (True, False)}
    assert {key for key, slip in slips.items() if slip == AIMED_HOLD_SLIP} == {
        ("arctic/mixer", "grasp", True), ("arctic/mixer", "grasp", False), ("arctic/phone", "grasp", True)}
    assert all(slip == float("inf") for slip in slips.values() if slip != AIMED_HOLD_SLIP)
    assert module._work_tag("arctic/mixer", "grasp", AIMED_HOLD_SLIP).startswith("_aim")
    assert module._work_tag("arctic/mixer", "articulate", float("inf")) == ""
    assert module._work_tag("arctic/phone", "grasp", float("inf")) == ""
    assert module._work_tag("arctic/phone", "grasp", AIMED_HOLD_SLIP) == "_slip50mm"
