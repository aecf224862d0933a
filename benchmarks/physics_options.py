"""What MuJoCo's solver options and a larger step buy on the D-Grasp scene, and what they cost in grasps.

Each variant patches the scene's spec (``hoi_gym.sim.scene.new_spec``) and runs, on the references of
``--reference-file`` (train and test) × ``--seeds`` reset seeds, the scripted approach+close through
the evaluation protocol (its success, and the mean wall-clock of one mj_step) and, for the step
variants, Label+PD (one episode per reference). A ``stepN`` variant keeps the control period
(13 × 2.22 ms) with N substeps of 13/N × 2.22 ms. Prints ``name: value`` lines.

    python benchmarks/physics_options.py --reference-file results/dgrasp_recipes_mustard_references.npz \
        [--seeds 3] [--variants base noslip0 step9]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

import hoi_gym.envs.dgrasp as dgrasp_env
import hoi_gym.envs.dgrasp_config as dgrasp_config
import hoi_gym.sim.scene as scene
from hoi_gym.approach_close import ApproachClosePolicy
from hoi_gym.envs.dgrasp_config import FRAME_SKIP
from hoi_gym.evaluation import evaluate, zero_policy
from hoi_gym.grasps import load_references

OPTIONS = {
    "base": {}, "noslip0": {"noslip_iterations": 0}, "noslip2": {"noslip_iterations": 2},
    "iterations20": {"iterations": 20}, "tolerance1e-6": {"tolerance": 1e-6}, "ls10": {"ls_iterations": 10},
    "ccd10": {"ccd_iterations": 10}, "pyramidal": {"cone": mujoco.mjtCone.mjCONE_PYRAMIDAL},
    "cg": {"solver": mujoco.mjtSolver.mjSOL_CG},
}
STEPS = {"step9": 9, "step7": 7}


def _apply(spec: mujoco.MjSpec, options: dict, timestep: float) -> mujoco.MjSpec:
    """``spec`` with the step ``timestep`` and the solver ``options`` (MjOption fields)."""
    spec.option.timestep = timestep
    for key, value in options.items():
        setattr(spec.option, key, value)
    return spec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference-file", required=True)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--variants", nargs="+", default=[*OPTIONS, *STEPS], choices=[*OPTIONS, *STEPS])
    args = parser.parse_args()
    refs = load_references(args.reference_file, "train") + load_references(args.reference_file, "test")
    base_spec, timer = scene.new_spec, {"s": 0.0, "n": 0}
    raw = mujoco.mj_step

    def timed(m, d, nstep=1):
        t = time.perf_counter()
        raw(m, d, nstep)
        timer["s"] += time.perf_counter() - t
        timer["n"] += nstep
    mujoco.mj_step = timed
    for name in args.variants:
        skip = STEPS.get(name, FRAME_SKIP)
        dt = scene.TIMESTEP * FRAME_SKIP / skip  # the same control period
        scene.new_spec = lambda *a, _o=OPTIONS.get(name, {}), _dt=dt, **k: _apply(base_spec(*a, **k), _o, _dt)
        dgrasp_config.TIMESTEP = dgrasp_env.TIMESTEP = dt  # the envs' window and render rate
        timer.update(s=0.0, n=0)
        held = [e["success"] for e in evaluate(ApproachClosePolicy(), refs * args.seeds, desc=name, frame_skip=skip)]
        print(f"{name}_scripted_success: {np.mean(held):.3f}")
        print(f"{name}_mj_step_us: {1e6 * timer['s'] / timer['n']:.1f}")
        print(f"{name}_physics_ms_per_control_step: {1e3 * timer['s'] / timer['n'] * skip:.3f}")
        if name in STEPS or name == "base":
            label = [e["success"] for e in evaluate(zero_policy, refs, from_label=True, desc=name, frame_skip=skip)]
            print(f"{name}_label_pd_success: {np.mean(label):.3f}")


if __name__ == "__main__":
    main()
