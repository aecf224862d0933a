"""IK accuracy and cost per action of HOI/Handover-v0's controller settings (solver, iterations, LM
damping) against the reference, mink at the controller's default iterations and damping (20, 1):
for each setting, the pose error of the IK solution (forward kinematics of the returned joint
targets against the action's target) over reachable actions, and the ms per solve.

The states are those of ``handover_throughput.py``'s episodes (every other env step); from each,
one action uniform in +-0.3 and one in +-1 of the action range. Reachable: the reference's solve
comes within 1 mm. Prints ``name: value`` lines (errors in mm and mrad; ``all_mean``: the mean
position error over every action, reachable or not; ``unreachable_mean``: the mean position and
rotation error over the others, how near each gets).

    python benchmarks/handover_ik.py [--steps 300]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from handover_throughput import scenes
from hoi_gym.envs import HandoverEnv
from hoi_gym.envs.handover import IK_ITERATIONS, IK_LM_DAMPING
from hoi_gym.frames import geodesic_angle
from hoi_gym.robot import PandaController, action_to_target
from hoi_gym.robot.ik import DEFAULT_SOLVER

# (iterations, LM damping, solver); "reference": mink at the controller's default iterations and damping
SETTINGS = {"reference": (20, 1.0, "mink"), "iter5": (5, 1.0, "mink"), "iter3": (3, 1.0, "mink"),
            "iter2": (2, 1.0, "mink"), "env_mink": (IK_ITERATIONS, IK_LM_DAMPING, "mink"),
            "iter1": (1, IK_LM_DAMPING, "mink"), "dls20": (20, 1.0, "dls"),
            "env": (IK_ITERATIONS, IK_LM_DAMPING, DEFAULT_SOLVER)}


def states(steps: int) -> list[tuple[int, np.ndarray]]:
    """(scene index, full physics state) every other step of the throughput benchmark's episodes."""
    env = HandoverEnv(scenes=scenes(), setting="simultaneous")
    env.reset(seed=0)
    spec, out = mujoco.mjtState.mjSTATE_FULLPHYSICS, []
    for k, a in enumerate(np.random.default_rng(0).uniform(-0.3, 0.3, (steps, 6)).astype(np.float32)):
        _, _, terminated, truncated, _ = env.step(a)
        if k % 2 == 0:
            state = np.empty(mujoco.mj_stateSize(env.model, spec))
            mujoco.mj_getState(env.model, env.data, state, spec)
            out.append((env.scenes.index(env.human_scene), state))
        if terminated or truncated:
            env.reset()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    env = HandoverEnv(scenes=scenes(), setting="simultaneous")
    rng = np.random.default_rng(1)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    rows = {name: [] for name in SETTINGS}  # (seconds, position error, angle) per action
    shown = None
    for scene, state in states(args.steps):
        if scene != shown:
            env.reset(seed=0, options={"scene": scene})
            shown, m = scene, env.model
            controllers = {name: PandaController(m, env.panda, iterations=it, lm_damping=lm, solver=solver)
                           for name, (it, lm, solver) in SETTINGS.items()}
            solved = mujoco.MjData(m)
        d = env.data
        mujoco.mj_setState(m, d, state, spec)
        mujoco.mj_forward(m, d)
        for scale in (0.3, 1.0):
            target_pos, target_quat = action_to_target(rng.uniform(-scale, scale, 6), *env.ee_pose())
            for name, controller in controllers.items():
                start = time.perf_counter()
                q = controller.joint_targets(d, target_pos, target_quat)
                seconds = time.perf_counter() - start
                solved.qpos[:] = d.qpos
                solved.qpos[env.panda.arm_qpos] = q
                mujoco.mj_kinematics(m, solved)
                hand = env.panda.hand_body
                rows[name].append((seconds, np.linalg.norm(solved.xpos[hand] - target_pos),
                                   geodesic_angle(solved.xquat[hand], target_quat)))
    reachable = np.array(rows["reference"])[:, 1] < 1e-3
    print(f"actions: {len(reachable)}")
    print(f"reachable: {int(reachable.sum())}")
    for name, (iterations, damping, solver) in SETTINGS.items():
        r = np.array(rows[name])
        error, angle = 1e3 * r[reachable, 1], 1e3 * r[reachable, 2]
        print(f"{name}: {solver}, {iterations} iterations, lm_damping {damping}")
        print(f"{name}_ms: {1e3 * r[:, 0].mean():.2f}")
        print(f"{name}_median_mm: {np.median(error):.2f}")
        print(f"{name}_p90_mm: {np.percentile(error, 90):.2f}")
        print(f"{name}_max_mm: {error.max():.1f}")
        print(f"{name}_median_mrad: {np.median(angle):.2f}")
        print(f"{name}_p90_mrad: {np.percentile(angle, 90):.2f}")
        print(f"{name}_all_mean_mm: {1e3 * r[:, 1].mean():.1f}")
        print(f"{name}_unreachable_mean_mm: {1e3 * r[~reachable, 1].mean():.1f}")
        print(f"{name}_unreachable_mean_mrad: {1e3 * r[~reachable, 2].mean():.1f}")


if __name__ == "__main__":
    main()
