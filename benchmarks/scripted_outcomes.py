"""How the scripted approach+close's outcomes are spread: over reset seeds, over references, over the
controller's own settings, and how far the state before the table drops predicts them.

On the references of ``--reference-file`` (train and test; default: the right hand's bundled
``--object``), every reference ``--seeds`` times (repeat r of reference i seeded r·n + i):

- ``variant <name>``: success of ApproachClosePolicy with one setting changed (closing torque cap,
  finger gain, arrival distance, squeeze margin towards the label);
- ``start scale <s>``: the default controller from starts a fraction s of the way from the label to
  each reference's pre-grasp start (s = 1: the start itself), and how many references it never holds;
- ``per-reference hold rates``: each reference's success over the seeds of the default controller;
- ``auc ...``: held-out AUC of a logistic regression (L2, LBFGS) from the policy's observation at
  the last grasping step (just before the table drops) to held / dropped: on new references (4
  folds by reference), on the same references (leave one seed out), and, for comparison, the
  reference's own hold rate on the other seeds as the score.

Prints ``name: value`` lines.

    python benchmarks/scripted_outcomes.py [--reference-file out/mustard_right.npz] [--seeds 5]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from hoi_gym.approach_close import ApproachClosePolicy
from hoi_gym.envs.dgrasp_config import GRASP_STEPS
from hoi_gym.evaluation import evaluate
from hoi_gym.grasps import load_reference_set, load_references
from hoi_gym.synthesis.generator import GeneratorConfig


class RecordingPolicy(ApproachClosePolicy):
    """The default controller, keeping the observation it gets at the last grasping step (F,)."""

    def __init__(self):
        super().__init__()
        self.observations: list[np.ndarray] = []

    def __call__(self, episode, obs=None):
        if episode.steps == GRASP_STEPS - 1:
            self.observations.append(np.asarray(obs, dtype=np.float64).copy())
        return super().__call__(episode, obs)


def auc(score: np.ndarray, label: np.ndarray) -> float:
    """Area under the ROC curve of ``score`` (N,) for the binary ``label`` (N,) (ties count half)."""
    pos, neg = score[label == 1], score[label == 0]
    return float((pos[:, None] > neg[None, :]).mean() + 0.5 * (pos[:, None] == neg[None, :]).mean())


def logistic_scores(x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, l2: float = 1e-2) -> np.ndarray:
    """Logits (M,) on ``x_test`` (M, F) of an L2-regularized logistic regression fit on (N, F), (N,),
    features standardized by the training set's statistics."""
    mu, sd = x_train.mean(0), x_train.std(0) + 1e-6
    a = torch.tensor((x_train - mu) / sd, dtype=torch.float32)
    b = torch.tensor(y_train, dtype=torch.float32)
    w = torch.zeros(a.shape[1], requires_grad=True)
    c = torch.zeros(1, requires_grad=True)
    opt = torch.optim.LBFGS([w, c], max_iter=200)

    def closure():
        opt.zero_grad()
        loss = torch.nn.functional.binary_cross_entropy_with_logits(a @ w + c, b) + l2 * (w**2).sum()
        loss.backward()
        return loss

    opt.step(closure)
    return (torch.tensor((x_test - mu) / sd, dtype=torch.float32) @ w + c).detach().numpy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference-file", default="", help="a references file (default: the bundled set's --object)")
    parser.add_argument("--object", default="ycb/006_mustard_bottle")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--no-variants", action="store_true", help="only the default controller")
    parser.add_argument("--start-scales", type=float, nargs="*", default=[0.0, 0.25, 0.5, 0.75])
    args = parser.parse_args()
    if args.reference_file:
        refs = load_references(args.reference_file, "train") + load_references(args.reference_file, "test")
    else:
        refs = [r for r in load_reference_set("ycb", "right", "all") if r.object_name == args.object]
    n, k = len(refs), args.seeds
    g = GeneratorConfig()
    variants = {} if args.no_variants else {
        "torque x0.7": {"torque": 0.7 * g.hold_torque}, "torque x1.5": {"torque": 1.5 * g.hold_torque},
        "finger gain x2": {"finger_kp": 2 * g.finger_kp}, "arrive 1 cm": {"arrive": 0.01},
        "margin 0.1": {"margin": 0.1}, "margin 0.3": {"margin": 0.3}, "margin 0.6": {"margin": 0.6}}
    recorder = RecordingPolicy()
    y = np.array([e["success"] for e in evaluate(recorder, refs * k, desc="default")])
    x, ref_of = np.stack(recorder.observations), np.tile(np.arange(n), k)
    print(f"episodes: {len(y)} ({n} references x {k} seeds)")
    print(f"variant default: {y.mean():.3f}")
    for name, kwargs in variants.items():
        s = np.array([e["success"] for e in evaluate(ApproachClosePolicy(**kwargs), refs * k, desc=name)])
        print(f"variant {name}: {s.mean():.3f}")
    for scale in args.start_scales:
        moved = [r.replace(start_qpos=r.qpos + scale * (r.start_qpos - r.qpos)) for r in refs]
        held = np.array([e["success"] for e in evaluate(ApproachClosePolicy(), moved * k, desc=f"start {scale}")])
        never = int((held.reshape(k, n).mean(0) == 0).sum())
        print(f"start scale {scale}: {held.mean():.3f} (references never held: {never})")
    rates = np.array([y[ref_of == i].mean() for i in range(n)])
    print("per-reference hold rates:", " ".join(f"{r:.2f}" for r in np.sort(rates)))
    print(f"references never held: {int((rates == 0).sum())}, always held: {int((rates == 1).sum())}")
    folds = np.random.default_rng(0).permutation(n) % 4
    new = np.zeros(len(y))
    for f in range(4):
        test = np.isin(ref_of, np.where(folds == f)[0])
        new[test] = logistic_scores(x[~test], y[~test], x[test])
    print(f"auc observation, new references: {auc(new, y):.3f}")
    same, own = np.zeros(len(y)), np.zeros(len(y))
    for r in range(k):
        test = np.arange(len(y)) // n == r
        same[test] = logistic_scores(x[~test], y[~test], x[test])
        other = np.array([y[(ref_of == i) & ~test].mean() for i in range(n)])
        own[test] = other[ref_of[test]]
    print(f"auc observation, same references (leave one seed out): {auc(same, y):.3f}")
    print(f"auc reference's own hold rate, same references: {auc(own, y):.3f}")
    mixed = np.isin(ref_of, np.where((rates > 0) & (rates < 1))[0])
    print(f"auc on the mixed references only: observation {auc(same[mixed], y[mixed]):.3f}, "
          f"own hold rate {auc(own[mixed], y[mixed]):.3f}")


if __name__ == "__main__":
    main()
