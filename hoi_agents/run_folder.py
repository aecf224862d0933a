"""A training run's folder, shared by the trainers (PPO, TD3 + BC): the checkpoint's place, the
refusal to overwrite a run or to resume it with other settings, the saved config, and the ``with``
block that closes the trainer however training ends."""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from hoi_agents import checkpoint
from hoi_agents.config import differences, from_dict

CHECKPOINT = "checkpoint.pt"


class RunFolder:
    """Base of a trainer whose run lives in ``run_dir``. Subclasses set ``CONFIG`` (their config
    dataclass) and ``RESUMABLE`` (fields a resumed run may change), call :meth:`_open` first in
    ``__init__`` and define ``close()``."""

    CONFIG: ClassVar[type]
    RESUMABLE: ClassVar[tuple[str, ...]] = ()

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
        return from_dict(cls.CONFIG, checkpoint.load(Path(run_dir) / CHECKPOINT)["config"])

    @property
    def checkpoint_path(self) -> Path:
        """The run's checkpoint file."""
        return self.run_dir / CHECKPOINT

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
