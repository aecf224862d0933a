"""``hoi plot``: learning curves from a run's progress.csv as one PNG, against env frames: PPO's
(episode return, evaluation success where the run measured it, step reward, KL / learning rate,
policy std, frames/s), ArtiGrasp's PPO (the same, with the batch's episode success and articulation
angle error instead of the evaluation), D-Grasp TD3's (episode return, evaluation success, critic and actor losses,
Q, frames/s) or the handover TD3 + BC's (episode and evaluation success, BC / aux / critic losses,
Q); against epochs: the grasp predictor's (loss, train / validation AUC, validation precision,
recall, accuracy). Whichever the file holds."""

from __future__ import annotations

import csv
from pathlib import Path

PANELS = (("episode_return", "episode return"), ("step_reward", "mean step reward"), ("kl", "approx. KL"),
          ("lr", "learning rate"), ("std", "policy std"), ("fps", "frames / s"))
TD3BC_PANELS = (("success", "episode success (expert and RL)"), ("eval_success", "evaluation success"),
                ("loss_bc", "BC loss [m]"), ("loss_aux", "aux goal loss [m]"), ("loss_qvalue", "critic loss"),
                ("q", "mean Q"))


TD3_PANELS = (("episode_return", "episode return"), ("eval_success", "evaluation success"),
              ("loss_qvalue", "critic loss"), ("q", "mean Q"), ("loss_actor", "actor loss"), ("fps", "frames / s"))
PREDICTOR_PANELS = (("loss", "training loss (BCE)"), ("train_auc", "train AUC"), ("val_auc", "validation AUC"),
                    ("val_precision", "validation precision"), ("val_recall", "validation recall"),
                    ("val_accuracy", "validation accuracy"))


PPO_SUCCESS = ("eval_success", "evaluation success")  # runs from before the in-training evaluation lack it
ARTIGRASP_PANELS = (("episode_return", "episode return (mean over hands)"), ("success", "episode success"),
                    ("angle_error", "articulation |target - angle| [rad]"), *PANELS[1:])


def panels(columns) -> tuple[str, tuple]:
    """The algorithm and the panels of a progress.csv with these columns: the handover TD3 + BC's
    has ``loss_aux``, D-Grasp TD3's ``loss_actor``, the grasp predictor's ``val_auc``, ArtiGrasp's PPO ``angle_error``."""
    if "loss_aux" in columns:
        return "TD3 + BC", TD3BC_PANELS
    if "loss_actor" in columns:
        return "TD3", TD3_PANELS
    if "val_auc" in columns:
        return "grasp predictor", PREDICTOR_PANELS
    if "angle_error" in columns:
        return "ArtiGrasp PPO", ARTIGRASP_PANELS
    return "PPO", (PANELS[:1] + (PPO_SUCCESS,) + PANELS[1:]) if PPO_SUCCESS[0] in columns else PANELS


def read_progress(path: Path) -> dict[str, list[float]]:
    """Columns of a progress.csv as float lists; ValueError naming the file and what is wrong
    (no rows, a missing column, a short row, a value that is not a number)."""
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except (csv.Error, UnicodeDecodeError) as exc:
        raise ValueError(f"{path} is not a progress.csv of hoi train: {exc}") from None
    if not rows:
        raise ValueError(f"{path} has no rows yet")
    missing = [k for k in ("frames", *(key for key, _ in panels(rows[0])[1])) if k not in rows[0]]
    if missing:
        raise ValueError(f"{path} is not a progress.csv of hoi train: no column {', '.join(missing)}")
    cols = {k: [] for k in rows[0] if k is not None}
    for line, row in enumerate(rows, start=2):
        for k in cols:
            try:
                cols[k].append(float(row[k]))
            except (TypeError, ValueError):  # None: a short row; text: not a number
                raise ValueError(f"{path} line {line}: column {k!r} holds {row[k]!r}, not a number") from None
    return cols


def plot_progress(run_dir: Path, out: Path | None = None) -> Path:
    """Write the curves of ``run_dir/progress.csv`` against env frames to ``out`` (default
    ``run_dir/curves.png``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = run_dir / "progress.csv"
    if not path.is_file():
        raise FileNotFoundError(f"no progress.csv in {run_dir}")
    cols = read_progress(path)
    algorithm, shown = panels(cols)
    by_epoch = algorithm == "grasp predictor"  # offline: the same data every epoch
    frames = cols["iteration"] if by_epoch else [f / 1e6 for f in cols["frames"]]
    cols_per_row = (len(shown) + 1) // 2
    fig, axes = plt.subplots(2, cols_per_row, figsize=(4 * cols_per_row, 6), constrained_layout=True)
    for ax, (key, title) in zip(axes.flat, shown):
        points = [(f, v) for f, v in zip(frames, cols[key]) if v == v]  # NaN: not measured that iteration
        ax.plot(*zip(*points) if points else ([], []), lw=0.8, marker="." if len(points) < 50 else None)
        ax.set_title(title)
        if key == "lr":
            ax.set_yscale("log")
        ax.set_xlabel("epoch" if by_epoch else "env frames [M]")
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(shown):]:
        ax.axis("off")
    fig.suptitle(f"{algorithm}, {run_dir.name}")
    out = out or run_dir / "curves.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
