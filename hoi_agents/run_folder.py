"""A training run's folder, shared by the trainers (PPO, TD3, TD3 + BC, the grasp predictor): the
checkpoint's place, the refusal to overwrite a run or to resume it with other settings, the saved
config, the ``with`` block that closes the trainer however training ends, and the loop of the
trainers that run one ``step()`` per iteration (progress.csv, TensorBoard, bar, checkpoints)."""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path
from typing import Any, Callable, ClassVar

from hoi_agents import checkpoint
from hoi_agents.config import differences, from_dict

CHECKPOINT = "checkpoint.pt"
BUFFER = "buffer-{}"  # the replay buffer's dump beside an off-policy run's checkpoint, by iteration
PROGRESS = "progress.csv"
CONFIG = "config.json"
POLICY = "policy.pt"  # a saved run's policy file (policy.save_run), where git keeps it


def policy_file(run_dir: Path) -> Path | None:
    """The file holding ``run_dir``'s policy: its checkpoint, else a saved run's policy file; None if neither."""
    return next((f for f in (run_dir / CHECKPOINT, run_dir / POLICY) if f.is_file()), None)


def policy_path(path: str | Path) -> Path:
    """The file a policy argument names: ``path`` itself, or for a folder its :func:`policy_file`
    (FileNotFoundError when it holds neither a run's checkpoint nor a saved run's policy file)."""
    path = Path(path)
    if not path.is_dir():
        return path
    found = policy_file(path)
    if found is None:
        raise FileNotFoundError(f"no {CHECKPOINT} (a run) or {POLICY} (a saved run) in {path}")
    return found


class RunFolder:
    """Base of a trainer whose run lives in ``run_dir``. Subclasses set ``CONFIG`` (their config
    dataclass) and ``RESUMABLE`` (fields a resumed run may change), call :meth:`_open` first in
    ``__init__`` and define ``close()``."""

    CONFIG: ClassVar[type]
    RESUMABLE: ClassVar[tuple[str, ...]] = ()
    progress = True  # progress bars (iterations, in-training evaluations); iterate's ``progress`` sets it

    def _open(self, cfg: Any, run_dir: str | Path, resume: bool) -> dict | None:
        """Bind ``run_dir``; with ``resume`` return its checkpoint (ValueError naming every field
        of ``cfg`` other than the run's, but ``RESUMABLE``), else None (FileExistsError when the
        folder already holds a run)."""
        self.run_dir = Path(run_dir)
        if not resume:
            if self.checkpoint_path.exists():
                raise FileExistsError(f"{self.run_dir} already holds a run; pass resume=True (--resume) or pick a "
                                      "new folder")
            return None
        state = checkpoint.load(self.checkpoint_path)
        changed = differences(from_dict(self.CONFIG, state["config"]), cfg, ignore=self.RESUMABLE)
        if changed:
            raise ValueError(f"{self.run_dir} holds a run with other settings ("
                             + ", ".join(f"{n}: {a!r} in the run, {b!r} asked" for n, a, b in changed)
                             + "); resume it with its own settings or start a new run in another folder")
        return state

    @classmethod
    def saved_config(cls, run_dir: str | Path) -> Any:
        """The config of the run in ``run_dir`` (FileNotFoundError / ValueError: no readable checkpoint)."""
        return cls.config_of(checkpoint.load(Path(run_dir) / CHECKPOINT))

    @classmethod
    def config_of(cls, state: dict) -> Any:
        """The config a checkpoint or policy file ``state`` was made with."""
        return from_dict(cls.CONFIG, state["config"])

    @property
    def checkpoint_path(self) -> Path:
        """The run's checkpoint file."""
        return self.run_dir / CHECKPOINT

    def _save_with_buffer(self, buffer, state: dict) -> Path:
        """Dump the replay ``buffer`` into ``run_dir/buffer-<iteration>/`` (TorchRL's ``dumps``),
        then write ``state`` with that folder's name under ``"buffer"`` as the checkpoint (atomic),
        then remove older dumps, so a kill at any point leaves a checkpoint and its buffer."""
        name = BUFFER.format(self.iteration)
        folder = self.run_dir / name
        if folder.exists():  # left by a run that stopped before its checkpoint named it
            shutil.rmtree(folder)
        buffer.dumps(folder)
        path = checkpoint.save_atomic({**state, "buffer": name}, self.checkpoint_path)
        for old in self.run_dir.glob(BUFFER.format("*")):
            if old.name != name:
                shutil.rmtree(old)
        self.saved_iteration = self.iteration
        return path

    def iterate(self, desc: str, progress: bool = True, postfix: Callable[[dict], dict] | None = None) -> list[dict]:
        """Run ``self.step()`` (one iteration: returns its row, advances ``self.iteration``) until
        ``self.cfg.iterations``: each row appended to progress.csv (rows after a resumed checkpoint's
        iteration dropped first) and TensorBoard (``tb/``, NaNs left out), the bar (``desc``,
        ``postfix(row)``; ``progress``, kept in ``self.progress``: bars at all) moved, ``self.save()``
        every ``cfg.checkpoint_every`` iterations and at the last; returns the rows of this call."""
        from torch.utils.tensorboard import SummaryWriter
        from tqdm import tqdm

        cfg, self.progress = self.cfg, progress
        self.run_dir.mkdir(parents=True, exist_ok=True)
        checkpoint.truncate_progress(self.run_dir / PROGRESS, self.iteration)
        writer = SummaryWriter(str(self.run_dir / "tb"), purge_step=self.iteration)
        rows = []
        bar = tqdm(total=cfg.iterations, initial=self.iteration, desc=desc, disable=not progress)
        try:
            while self.iteration < cfg.iterations:
                row = self.step()
                rows.append(row)
                checkpoint.append_progress(self.run_dir / PROGRESS, row)
                for k, v in row.items():
                    if k != "iteration" and not math.isnan(v):
                        writer.add_scalar(k, v, self.iteration)
                bar.update(1)
                if postfix is not None:
                    bar.set_postfix(postfix(row))
                if self.iteration % cfg.checkpoint_every == 0 or self.iteration == cfg.iterations:
                    self.save()
        finally:
            bar.close()
            writer.close()
        return rows

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def training_cost(run_dir: str | Path, state: dict | None = None) -> dict:
    """A run's training cost: ``iterations`` and ``frames`` (its checkpoint's), ``hours`` of collection
    and updates (progress.csv's rows up to that iteration) plus its warm start's (``warm_start_s``: a
    PPO run with demonstrations), and ``warm_start_h`` alone. ``state``: the checkpoint, default
    ``run_dir``'s. FileNotFoundError when a run of iterations has no progress.csv."""
    run_dir = Path(run_dir)
    state = checkpoint.load(run_dir / CHECKPOINT) if state is None else state
    n, warm = state["iteration"], state.get("warm_start_s", 0.0)
    seconds = warm
    if n > 0:
        if not (run_dir / PROGRESS).is_file():
            raise FileNotFoundError(f"{run_dir / PROGRESS} is missing: the run's {n} iterations have no record of their cost")
        with (run_dir / PROGRESS).open(newline="") as f:
            seconds += sum(float(r["collect_s"]) + float(r["update_s"]) for r in csv.DictReader(f) if int(r["iteration"]) <= n)
    return {"iterations": n, "frames": state["frames"], "hours": round(seconds / 3600, 2),
            "warm_start_h": round(warm / 3600, 2)}
