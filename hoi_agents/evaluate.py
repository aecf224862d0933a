"""``hoi eval dgrasp``: a trained policy (and optionally the non-learned baselines) through the
D-Grasp evaluation protocol of ``hoi_gym.evaluation``; writes <out>.json and <out>.md.

Imports no torch until a policy is loaded: the CLI builds its flags from here (``add_arguments``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

from hoi_gym.evaluation import (BASELINES, ApproachClosePolicy, evaluate, evaluate_motion, summarize, write_results,
                                zero_policy)
from hoi_gym.io import check_writable_dir

if TYPE_CHECKING:
    from hoi_agents.policy import TrainedPolicy

POLICY_ROW = "Ours (PPO)"
TD3_ROW = "Ours (TD3)"  # a policy trained with --algo td3
WARM_START_ROW = "Ours (BC warm start)"  # a PPO run's iteration 0 with --ppo.demos: no PPO iteration yet
STATIC_ROW = "Ours + static grasp"
FLAT_ROW = "Flat-RL"  # --flat-policy: a policy trained with --env.flat true (no grasp / motion split)
SCRIPTED_ROW = "Scripted approach+close"  # scripts/evaluate_baselines.py's name for it
CHECKPOINT = "checkpoint.pt"  # hoi_agents.run_folder.CHECKPOINT (not imported: that pulls in torch)


def policy_row(policy: TrainedPolicy) -> str:
    """The table's name of ``policy``'s row: WARM_START_ROW for a warm start alone, TD3_ROW for a TD3
    policy, else POLICY_ROW."""
    if policy.warm_start_only:
        return WARM_START_ROW
    return TD3_ROW if policy.algorithm == "td3" else POLICY_ROW


def split_references(policy: TrainedPolicy, split: str, limit: int | None, references: Path | None = None) -> list:
    """The first ``limit`` (None: all) references of ``split`` the policy is evaluated on: those of
    its hand in the file ``references`` if given (ValueError if it has none), else those of its
    training collection (its run's reference file, objects and label noise)."""
    env = policy.config.env
    if references is not None:  # the file as it is: none of the run's object selection or label noise
        env = dataclasses.replace(env, reference_file=str(references), objects=(), label_noise=0.0)
    refs = env.references(split)
    return refs[:limit] if limit else refs


def check_references_file(policy: TrainedPolicy, splits, references: Path, compare: Path | None) -> None:
    """``--references``' checks: the file exists, has references of the policy's hand in every split,
    all of rigid objects the D-Grasp env loads; ``--compare`` only with a results JSON made on the
    same file (its rows would otherwise sit beside ours under the same split names). ValueError /
    FileNotFoundError naming the problem."""
    from hoi_gym.objects import check_object_name

    if not references.is_file():
        raise FileNotFoundError(f"--references: no references file {references}")
    for split in splits:
        try:
            refs = split_references(policy, split, None, references)
        except ValueError as exc:
            raise ValueError(f"--references: {exc} (--splits chooses the splits)") from None
        for ref in refs:
            if ref.part is not None:
                raise ValueError(f"--references: {references} holds references on a part of {ref.object_name!r} "
                                 "(articulated); hoi eval dgrasp grasps rigid objects")
            try:
                check_object_name(ref.object_name)
            except (ValueError, FileNotFoundError) as exc:
                raise ValueError(f"--references: {references}: {exc}") from None
    if compare is not None:
        made_on = json.loads(Path(compare).read_text()).get("meta", {}).get("references")
        if made_on != str(references):
            raise ValueError(f"--compare {compare} was measured on {made_on or 'its policy collection'}, not on "
                             f"--references {references}: its rows would not compare")


def default_out(policy_spec: str | Path) -> Path:
    """Where results go without ``out``: ``<run>/dgrasp_eval`` for a run's checkpoint, else
    ``out/dgrasp_eval_<policy file stem>`` (``out/dgrasp_eval_bundled``); never a tracked file."""
    if str(policy_spec) == "bundled":
        return Path("out") / "dgrasp_eval_bundled"
    path = Path(policy_spec)
    return path.parent / "dgrasp_eval" if path.name == CHECKPOINT else Path("out") / f"dgrasp_eval_{path.stem}"


def check_out(out: Path) -> None:
    """Make sure <out>.json and <out>.md can be written (the folder is created); OSError if not."""
    for path in (out.with_suffix(".json"), out.with_suffix(".md")):
        if path.is_dir():
            raise IsADirectoryError(f"--out {out}: {path} is a folder")
    try:
        check_writable_dir(out.parent)
    except OSError as exc:
        raise OSError(exc.errno, f"--out {out}: {exc.strerror}") from None


def prepare(policy_spec: str | Path = "bundled", splits=("train", "test"), compare: Path | None = None,
            out: Path | None = None, limit: int | None = None, goals: int = 100,
            references: Path | None = None, motion: bool = False,
            flat_policy: str | Path | None = None) -> tuple[TrainedPolicy, dict | None, Path, TrainedPolicy | None]:
    """Every input check of ``evaluate_dgrasp``, before any episode runs: the policy (loaded),
    ``compare`` (read), ``out`` (writable; default ``default_out``), ``references`` (every split of
    the policy's hand in it), ``flat_policy`` (loaded: a Flat-RL policy of the same hand, with
    ``motion``). ValueError / OSError on bad input."""
    if limit is not None and limit < 1:
        raise ValueError(f"--limit must be positive, got {limit}")
    if goals < 1:
        raise ValueError(f"--goals must be positive, got {goals}")
    from hoi_agents.policy import load_policy

    policy = load_policy(None if str(policy_spec) == "bundled" else policy_spec)
    if policy.task != "dgrasp":
        raise ValueError(f"hoi eval dgrasp evaluates D-Grasp policies; {policy_spec} was trained on task {policy.task!r}")
    if policy.config.env.flat:
        raise ValueError(f"--policy {policy_spec} is a Flat-RL policy (it drives the wrist itself, so the motion "
                         "table's rows, the motion module's and the static grasp's, do not apply to it): pass it as "
                         "--flat-policy with --motion, beside a grasping policy")
    rows = None if compare is None else _rows_from(Path(compare), splits)
    if references is not None:
        check_references_file(policy, splits, Path(references), compare)
    flat = None if flat_policy is None else load_flat_policy(flat_policy, policy, motion)
    out = Path(out) if out is not None else default_out(policy_spec)
    check_out(out)
    return policy, rows, out, flat


def load_flat_policy(spec: str | Path, policy: TrainedPolicy, motion: bool) -> TrainedPolicy:
    """``--flat-policy``: the Flat-RL policy (trained with ``--env.flat true``; its run folder, a saved
    run's folder, checkpoint or policy file) of ``policy``'s hand, for the motion table (``motion``
    must be set). ValueError naming the flag and the problem."""
    from hoi_agents.policy import load_policy
    from hoi_agents.run_folder import policy_path

    if not motion:
        raise ValueError("--flat-policy adds a row to the motion table: it needs --motion")
    try:
        flat = load_policy(policy_path(spec))
    except (FileNotFoundError, ValueError) as exc:
        raise ValueError(f"--flat-policy {spec}: {exc}") from None
    if flat.task != "dgrasp" or not flat.config.env.flat:
        raise ValueError(f"--flat-policy {spec} is not a Flat-RL policy (a D-Grasp run trained with --env.flat true)")
    if flat.config.env.side != policy.config.env.side:
        raise ValueError(f"--flat-policy {spec} is a {flat.config.env.side} hand's, the policy a "
                         f"{policy.config.env.side} hand's")
    return flat


def evaluate_dgrasp(policy_spec: str | Path = "bundled", splits=("train", "test"), baselines: bool = False,
                    motion: bool = False, goals: int = 100, limit: int | None = None,
                    out: Path | None = None, seed: int = 0, compare: Path | None = None,
                    references: Path | None = None, flat_policy: str | Path | None = None) -> Path:
    """Evaluate the policy (``policy_spec``: a checkpoint / policy file, or 'bundled') on each
    reference split of its training collection, or of the references file ``references`` (objects
    it never saw: ``scripts/generate_reference_set.py --objects ... --out``); ``baselines`` adds
    the Label+PD, Label+IK and scripted approach+close rows, ``motion`` the easy / hard goal table (policy, and the policy with fingers frozen in motion);
    ``compare``: a results JSON written earlier (e.g. results/dgrasp_baselines.json) whose rows are
    added to the table for the same splits. ``flat_policy``: a Flat-RL policy (``--env.flat true``)
    whose row joins the motion table. ``out``: the output stem (default ``default_out``).
    Inputs are checked first (``prepare``). Returns the stem written."""
    policy, compare_rows, out, flat = prepare(policy_spec, splits, compare, out, limit, goals, references, motion,
                                              flat_policy)
    return run(policy, policy_spec, splits, baselines, motion, goals, limit, out, seed, compare, compare_rows,
               references, flat, flat_policy)


def run(policy: TrainedPolicy, policy_spec, splits, baselines: bool, motion: bool, goals: int, limit: int | None,
        out: Path, seed: int, compare: Path | None, compare_rows: dict | None, references: Path | None = None,
        flat: TrainedPolicy | None = None, flat_spec: str | Path | None = None) -> Path:
    """The evaluation itself, on inputs ``prepare`` checked (``flat``: the Flat-RL policy loaded from
    ``flat_spec``, or None)."""
    env_kwargs = policy.env_kwargs
    start = time.perf_counter()
    ours = policy_row(policy)
    rows: dict[str, dict] = {ours: {}}
    for split in splits:
        refs = split_references(policy, split, limit, references)
        rows[ours][split] = summarize(evaluate(policy, refs, seed=seed, desc=f"policy {split}", **env_kwargs))
        if baselines:
            for name, prepare_refs in BASELINES.items():
                rows.setdefault(name, {})[split] = summarize(
                    evaluate(zero_policy, prepare_refs(refs), from_label=True, seed=seed, desc=f"{name} {split}"))
            # from the pre-grasp start, in the env's defaults (no base controller under it)
            rows.setdefault(SCRIPTED_ROW, {})[split] = summarize(
                evaluate(ApproachClosePolicy(), refs, seed=seed, desc=f"scripted {split}"))
    if compare_rows is not None:
        rows.update(compare_rows)
    motion_rows = None
    if motion:
        refs = split_references(policy, "test" if "test" in splits else splits[0], limit, references)
        motion_rows = {ours: {}, STATIC_ROW: {}}
        for goal_range in ("easy", "hard"):
            for row, static in ((ours, False), (STATIC_ROW, True)):
                motion_rows[row][goal_range] = summarize(evaluate_motion(
                    policy, refs, goal_range, goals, seed, desc=f"{row} {goal_range}", static_grasp=static, **env_kwargs))
            if flat is not None:  # the same references and goals, its own env settings (flat=True among them)
                motion_rows.setdefault(FLAT_ROW, {})[goal_range] = summarize(evaluate_motion(
                    flat, refs, goal_range, goals, seed, desc=f"{FLAT_ROW} {goal_range}", **flat.env_kwargs))
    meta = {"policy": str(policy_spec), "compared_with": str(compare) if compare else None,
            "side": policy.config.env.side, "collection": policy.config.env.collection,
            "references": str(references) if references else None, "training": policy.meta,
            "flat_policy": str(flat_spec) if flat else None, "flat_training": flat.meta if flat else None,
            "limit": limit, "seed": seed, "goals": goals if motion else None,
            "wall_clock_s": round(time.perf_counter() - start, 1)}
    write_results(rows, out, meta, motion_rows)
    return out


def _rows_from(path: Path, splits) -> dict[str, dict]:
    """The rows of a results JSON for ``splits``; a clear error when it is missing, unreadable or
    lacks one."""
    if not path.is_file():
        raise FileNotFoundError(f"--compare: no results file {path}")
    try:
        rows = json.loads(path.read_text())["results"]
        if not isinstance(rows, dict) or not all(isinstance(v, dict) for v in rows.values()):
            raise TypeError("'results' is not a table of methods")
    except (ValueError, KeyError, TypeError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise ValueError(f"--compare: {path} is not a results JSON of hoi eval / evaluate_baselines ({exc!r})") from None
    for method, by_split in rows.items():
        missing = [s for s in splits if s not in by_split]
        if missing:
            raise ValueError(f"--compare: {path} has no {missing} results for {method!r}")
    return {method: {s: by_split[s] for s in splits} for method, by_split in rows.items()}


# ----------------------------------------------------------------------------- hoi eval dgrasp

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``hoi eval dgrasp``."""
    parser.add_argument("--policy", default="bundled", help="checkpoint or policy file, or 'bundled' (default)")
    parser.add_argument("--splits", nargs="+", default=["train", "test"], choices=["train", "test", "all"],
                        help="reference splits of the policy's training collection, or of --references "
                             "(default: train test)")
    parser.add_argument("--baselines", action="store_true",
                        help="add the Label+PD, Label+IK and scripted approach+close rows")
    parser.add_argument("--references", default=None,
                        help="evaluate on this references file's splits instead of the training collection's (e.g. "
                             "objects it never saw: scripts/generate_reference_set.py --objects ... --out)")
    parser.add_argument("--compare", default=None,
                        help="add the rows of an earlier results JSON (e.g. results/dgrasp_baselines.json)")
    parser.add_argument("--motion", action="store_true", help="add the motion table over random easy and hard goals")
    parser.add_argument("--goals", type=int, default=100, help="goals per motion set (default: 100, as SPEC)")
    parser.add_argument("--flat-policy", default=None,
                        help="with --motion: add the Flat-RL row, this policy (a run trained with --env.flat true: "
                             "its folder, checkpoint or policy file) on the same references and goals")
    parser.add_argument("--limit", type=int, default=None,
                        help="evaluate only the first N references of each split (default: all)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episodes and goals (default: 0)")
    parser.add_argument("--out", default=None,
                        help="output stem: <out>.json and <out>.md (default: <run>/dgrasp_eval for a run's "
                             "checkpoint.pt, else out/dgrasp_eval_<policy name>)")


def prepare_args(args: argparse.Namespace) -> tuple[TrainedPolicy, dict | None, Path, TrainedPolicy | None]:
    """``prepare`` on the parsed flags."""
    return prepare(args.policy, args.splits, Path(args.compare) if args.compare else None,
                   Path(args.out) if args.out else None, args.limit, args.goals,
                   Path(args.references) if args.references else None, args.motion, args.flat_policy)


def run_args(args: argparse.Namespace, prepared: tuple[TrainedPolicy, dict | None, Path, TrainedPolicy | None]) -> None:
    """``run`` on the parsed flags and what ``prepare_args`` checked; prints the table."""
    policy, compare_rows, out, flat = prepared
    run(policy, args.policy, args.splits, args.baselines, args.motion, args.goals, args.limit, out, args.seed,
        Path(args.compare) if args.compare else None, compare_rows, Path(args.references) if args.references else None,
        flat, args.flat_policy)
    print(out.with_suffix(".md").read_text())
    print(f"wrote {out.with_suffix('.json')} and {out.with_suffix('.md')}")
