"""Which physics lets a closing hand hold? Scripted approach+close and Label+PD per model variant.

Each variant changes one thing of the default model and runs, on a spread subset of a bundled
reference split, the evaluation protocol of :mod:`hoi_gym.evaluation` twice: the scripted
approach+close controller (:class:`hoi_gym.evaluation.ApproachClosePolicy`) from the references'
pre-grasp starts (60 grasping steps on the table, table removed, 5 s hold), and Label+PD (start at
the label, the table removed at once). Prints ``<variant>_<method>_success`` and
``_contact_ratio`` lines, and each variant's wall-clock seconds (what it costs).

    python benchmarks/grasp_physics.py [--every 21] [--variants default unit_inertia without_noslip no_start_rotation]
"""

from __future__ import annotations

import argparse
import time
from typing import Callable

import mujoco

from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.evaluation import ApproachClosePolicy, run_episode, summarize, zero_policy
from hoi_gym.grasps import load_reference_set
from hoi_gym.synthesis.generator import complete_references
from hoi_gym.grasps.pregrasp import PregraspConfig

Hook = Callable[[mujoco.MjModel], None]


def _no_noslip(model: mujoco.MjModel) -> None:
    model.opt.noslip_iterations = 0  # the model before the noslip solver was the default


def _pyramidal(model: mujoco.MjModel) -> None:
    model.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL


# variant -> (env kwargs, model hook applied to every scene the env builds, start poses redrawn
# from this distribution instead of the references' own)
VARIANTS: dict[str, tuple[dict, Hook | None, PregraspConfig | None]] = {
    "default": ({}, None, None),
    "unit_inertia": ({"object_inertia": "unit"}, None, None),
    "without_noslip": ({}, _no_noslip, None),
    "pyramidal": ({}, _pyramidal, None),
    "no_start_rotation": ({}, None, PregraspConfig(rotation=(0.0, 0.0))),
}


def run(variant: str, refs: list, side: str) -> dict[str, float]:
    kwargs, hook, starts = VARIANTS[variant]
    if starts is not None:
        refs = complete_references([r.replace(start_qpos=None) for r in refs], config=starts)
    env = DGraspMotionEnv(side=side, references=refs, **kwargs)
    out: dict[str, float] = {}
    try:
        for method, policy, from_label in (("scripted", None, False), ("label_pd", zero_policy, True)):
            episodes = []
            for i, ref in enumerate(refs):
                env.reset(seed=i, options={"reference": ref})  # the scene this episode runs in, for the hook
                if hook is not None:
                    hook(env.model)
                episodes.append(run_episode(env, policy or ApproachClosePolicy(), ref, from_label, i))
            s = summarize(episodes)
            out[f"{method}_success"] = s["success"]
            out[f"{method}_contact_ratio"] = s["contact_ratio"]
    finally:
        env.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--side", default="right")
    parser.add_argument("--split", default="train")
    parser.add_argument("--every", type=int, default=21, help="take every n-th reference of the split")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = parser.parse_args()
    refs = complete_references(load_reference_set("ycb", args.side, args.split)[::args.every])
    print(f"mujoco: {mujoco.__version__}")
    print(f"references: {len(refs)}")
    for variant in args.variants:
        t0 = time.perf_counter()
        for key, value in run(variant, refs, args.side).items():
            print(f"{variant}_{key}: {value:.3f}")
        print(f"{variant}_seconds: {time.perf_counter() - t0:.0f}")


if __name__ == "__main__":
    main()
