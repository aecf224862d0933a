"""How precise a D-Grasp grasp's actions must be: the scripted approach+close controller with white
Gaussian noise on its finger actions, by phase, and which physics settings make its holds robust to it.

On the train references of ``--objects`` (right hand, bundled set), each ``--repeats`` times (episode
k seeded k, the evaluation protocol: 60 grasping steps, the table removed, 5 s window), the controller's
action plus σ · N(0, 1) on the 45 finger dimensions (numpy seed 0), clipped to the action space by the
env:

- ``noise <σ> <phase>``: success with the noise in one phase: ``approach`` (before the controller
  closes), ``close`` (from its closing to the table's removal), ``hold`` (the 5 s window), ``all``;
- ``physics <variant> hold noise <σ>``: the same with ``--hold-sigma`` in the hold only, on a model
  with one setting changed after it is built (``friction x k``: every geom's sliding friction,
  ``finger armature x k``, ``impratio``, ``noslip``): what the held grasps' fragility comes from.

Prints ``name: value`` lines.

    python benchmarks/hold_sensitivity.py [--objects ycb/006_mustard_bottle] [--repeats 3]
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from hoi_agents.config import DGraspTask
from hoi_gym.approach_close import ApproachClosePolicy
from hoi_gym.envs.dgrasp_config import GRASP_STEPS
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.evaluation import run_episode
from hoi_gym.hand.builder import FINGER_ARMATURE

PHASES = ("approach", "close", "hold", "all")


class NoisyFingers:
    """:class:`ApproachClosePolicy` plus ``sigma`` · N(0, 1) on the finger actions in ``phase``; each
    object's model gets ``physics`` (:func:`change_physics`) at its first step (the env builds one
    model per object)."""

    def __init__(self, sigma: float, phase: str, rng: np.random.Generator, physics: tuple[str, float] = ("base", 0.0)):
        self.controller, self.sigma, self.phase, self.rng = ApproachClosePolicy(), sigma, phase, rng
        self.physics, self.changed = physics, []

    def __call__(self, env, obs: np.ndarray) -> np.ndarray:
        if not any(m is env.model for m in self.changed):
            change_physics(env.model, *self.physics)
            self.changed.append(env.model)
        a = self.controller(env, obs).astype(np.float64)
        closing = bool(a[6:].any())  # the controller's fingers are compliant (zero) until it closes
        phase = "hold" if env.steps >= GRASP_STEPS else ("close" if closing else "approach")
        if self.phase in ("all", phase):
            a[6:] += self.sigma * self.rng.standard_normal(a.size - 6)
        return a.astype(np.float32)


def change_physics(model: mujoco.MjModel, variant: str, value: float) -> None:
    """One setting of ``model`` changed in place (module docstring)."""
    if variant == "friction x":
        model.geom_friction[:, 0] *= value
    elif variant == "finger armature x":
        model.dof_armature[np.isclose(model.dof_armature, FINGER_ARMATURE)] *= value
    elif variant == "impratio":
        model.opt.impratio = value
    elif variant == "noslip":
        model.opt.noslip_iterations = int(value)
    elif variant != "base":
        raise ValueError(f"unknown physics variant {variant!r}")


def success(task: DGraspTask, repeats: int, sigma: float, phase: str, physics: tuple[str, float] = ("base", 0.0)) -> float:
    """Mean success of :class:`NoisyFingers` over the task's train references × ``repeats``."""
    refs = task.references("train") * repeats
    env = DGraspMotionEnv(side=task.side, references=refs, **task.policy_kwargs())
    policy, held = NoisyFingers(sigma, phase, np.random.default_rng(0), physics), []
    try:
        for k, ref in enumerate(refs):
            held.append(run_episode(env, policy, ref, False, k)["success"])
    finally:
        env.close()
    return float(np.mean(held))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", nargs="+", default=["ycb/006_mustard_bottle"])
    parser.add_argument("--repeats", type=int, default=3, help="episodes per train reference (reset seeds)")
    parser.add_argument("--sigmas", type=float, nargs="+", default=[0.0, 0.022, 0.05, 0.1, 0.2])
    parser.add_argument("--phase-sigma", type=float, default=0.2, help="the noise of the per-phase lines")
    parser.add_argument("--hold-sigma", type=float, default=0.05, help="the hold noise of the physics lines")
    args = parser.parse_args()
    task = DGraspTask(objects=tuple(args.objects))
    print(f"episodes per line: {len(task.references('train')) * args.repeats}")
    for sigma in args.sigmas:
        print(f"noise {sigma} all: {success(task, args.repeats, sigma, 'all'):.3f}", flush=True)
    for phase in PHASES[:3]:
        print(f"noise {args.phase_sigma} {phase}: {success(task, args.repeats, args.phase_sigma, phase):.3f}", flush=True)
    for physics in (("base", 0.0), ("friction x", 1.25), ("friction x", 1.5), ("finger armature x", 10.0),
                    ("finger armature x", 30.0), ("impratio", 100.0), ("noslip", 20)):
        name = "base" if physics[0] == "base" else f"{physics[0]} {physics[1]:g}".replace("x ", "x")
        value = success(task, args.repeats, args.hold_sigma, "hold", physics)
        print(f"physics {name} hold noise {args.hold_sigma}: {value:.3f}", flush=True)


if __name__ == "__main__":
    main()
