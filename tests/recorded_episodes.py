"""Recorded D-Grasp episodes: the envs' behaviour pinned before a refactor (issue 10).

Each case runs one env configuration for a few steps from a fixed seed, with actions from a fixed
RNG, and collects every step's observation, reward, termination flags, numeric ``info`` values and
the whole ``qpos``. ``tests/test_recorded_episodes.py`` replays the cases and compares them with
``tests/data/recorded_episodes.npz``, written by ``python tests/recorded_episodes.py`` from the code
being pinned. The cases cover both envs, both start poses, both feature layers, the ablation
switches, the Label+PD hold, a label without support (the table stops colliding with the hand), the
motion phase (table removed, wrist gains raised) and the episode after it in the same env (its
changes undone). The three references are stored beside the episodes (``recorded_references.npz``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hoi_gym.envs import DGraspEnv
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.grasps import load_reference_set, load_references, save_references

FILE = Path(__file__).parent / "data" / "recorded_episodes.npz"
REFERENCES = Path(__file__).parent / "data" / "recorded_references.npz"  # kept, so a new bundled set changes nothing


def _pick_from_bundled() -> list:
    """A can, the bowl and the first label without support, from the bundled right-hand set."""
    refs = load_reference_set("ycb", "right", "train")
    unsupported = next(i for i, r in enumerate(refs) if r.quality.get("table", 1.0) == 0)
    return [refs[i] for i in (0, 12 * 21, unsupported)]


def cases() -> dict[str, tuple]:
    """name -> (env factory, [(reset seed, reset options, steps, action scale)] episodes in one env)."""
    pick = load_references(REFERENCES)
    return {
        "grasp_default": (lambda: DGraspEnv(references=pick), [(3, {"reference": 0}, 25, 1.0),
                                                             (4, {"reference": 2}, 20, 0.5)]),
        "grasp_open_raw": (lambda: DGraspEnv(references=pick, start_pose="open", features="raw",
                                             wrist_guidance=False), [(5, {"reference": 1}, 20, 1.0)]),
        "grasp_ablations": (lambda: DGraspEnv(references=pick, goal_space=False, contact_reward=False,
                                              object_inertia="unit"), [(6, {"reference": 1}, 20, 1.0)]),
        "grasp_label_hold": (lambda: DGraspEnv(references=pick),
                             [(7, {"reference": 1, "start_qpos": pick[1].qpos, "hold_pose": pick[1].qpos}, 15, 1.0)]),
        "motion_two_episodes": (lambda: DGraspMotionEnv(references=pick, grasp_steps=8),
                                [(8, {"reference": 1}, 25, 0.3), (9, {"reference": 0}, 15, 0.3)]),
        "motion_flat_static": (lambda: DGraspMotionEnv(references=pick, grasp_steps=6, flat=True),
                               [(10, {"reference": 1}, 14, 0.3)]),
        "motion_static_grasp": (lambda: DGraspMotionEnv(references=pick, grasp_steps=6, static_grasp=True),
                                [(11, {"reference": 2}, 14, 0.3)]),
    }


def _numeric_info(info: dict) -> np.ndarray:
    """Every numeric value of ``info``, in key order, flattened to float64."""
    parts = [np.ravel(np.asarray(info[k], dtype=np.float64)) for k in sorted(info)
             if not isinstance(info[k], str)]
    return np.concatenate(parts)


def run(name: str) -> dict[str, np.ndarray]:
    """Arrays of case ``name``: obs, reward, done flags, numeric info, qpos per step (episodes in turn)."""
    make, episodes = cases()[name]
    env = make()
    rng = np.random.default_rng(0)
    rows = {"obs": [], "reward": [], "done": [], "info": [], "qpos": []}
    try:
        for seed, options, steps, scale in episodes:
            obs, info = env.reset(seed=seed, options=options)
            rows["obs"].append(obs), rows["info"].append(_numeric_info(info)), rows["qpos"].append(env.data.qpos.copy())
            rows["reward"].append(np.nan), rows["done"].append((False, False))
            for _ in range(steps):
                action = (scale * rng.uniform(-1, 1, env.action_space.shape)).astype(np.float32)
                obs, reward, terminated, truncated, info = env.step(action)
                rows["obs"].append(obs), rows["info"].append(_numeric_info(info))
                rows["qpos"].append(env.data.qpos.copy())
                rows["reward"].append(reward), rows["done"].append((terminated, truncated))
                if terminated or truncated:
                    break
    finally:
        env.close()
    return {k: np.array(v) for k, v in rows.items()}


if __name__ == "__main__":
    if "--write" not in sys.argv:
        sys.exit("usage: python tests/recorded_episodes.py --write   (overwrites " + str(FILE) + ")")
    if not REFERENCES.exists():
        save_references(REFERENCES, _pick_from_bundled())
    arrays = {f"{name}/{k}": v for name in cases() for k, v in run(name).items()}
    np.savez_compressed(FILE, **arrays)
    print(f"{FILE}: {len(cases())} cases, {FILE.stat().st_size / 1024:.0f} KiB")
