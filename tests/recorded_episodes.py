"""Recorded D-Grasp and ArtiGrasp episodes: the envs' behaviour pinned before a refactor (issues 10, 16).

Each case runs one env configuration for a few steps from a fixed seed, with actions from a fixed
RNG, and collects every step's observation, reward, termination flags, numeric ``info`` values and
the whole ``qpos`` (the parallel env: its ``state()``, both hands' rewards, flags and infos). ``tests/test_recorded_episodes.py`` replays the cases and compares them with
``tests/data/recorded_episodes.npz``, written by ``python tests/recorded_episodes.py`` from the code
being pinned. The cases cover both envs, both start poses, both feature layers, the ablation
switches, the Label+PD hold, a label without support (the table stops colliding with the hand), the
motion phase (table removed, wrist gains raised) and the episode after it in the same env (its
changes undone). The three references are stored beside the episodes (``recorded_references.npz``).
The ArtiGrasp cases (``artigrasp_*``, recorded before the hands' per-step work was batched) cover
``HOI/ArtiGraspHand-v0``'s two stages and kinds and ``artigrasp_v0.parallel_env``'s four roles,
a free and a welded base, wrist guidance off and the I_art ablation, on eight ketchup-bottle
references stored beside them (``recorded_artigrasp_references.npz``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hoi_gym.envs import DGraspEnv, artigrasp_v0
from hoi_gym.envs.artigrasp_hand import ArtiGraspHandEnv
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.grasps import load_reference_set, load_references, save_references

FILE = Path(__file__).parent / "data" / "recorded_episodes.npz"
REFERENCES = Path(__file__).parent / "data" / "recorded_references.npz"  # kept, so a new bundled set changes nothing
ARTIGRASP_REFERENCES = Path(__file__).parent / "data" / "recorded_artigrasp_references.npz"
KETCHUP = "arctic/ketchup"


def _pick_from_bundled() -> list:
    """A can, the bowl and the first label without support, from the bundled right-hand set."""
    refs = load_reference_set("ycb", "right", "train")
    unsupported = next(i for i, r in enumerate(refs) if r.quality.get("table", 1.0) == 0)
    return [refs[i] for i in (0, 12 * 21, unsupported)]


def _artigrasp_pick() -> list:
    """The first two bundled ketchup references of each hand and kind."""
    pool = artigrasp_v0.parallel_env(objects=(KETCHUP,)).pool
    return [ref for side in ("left", "right") for kind in ("grasp", "articulate")
            for ref in pool.references(KETCHUP, side, kind)[:2]]


def cases() -> dict[str, tuple]:
    """name -> (env factory, [(reset seed, reset options, steps, action scale)] episodes in one env)."""
    pick = load_references(REFERENCES)
    art = load_references(ARTIGRASP_REFERENCES)
    ag = dict(objects=(KETCHUP,), references=art)
    both = {"left_hand": 1, "right_hand": 0}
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
        "artigrasp_hand_stage1": (lambda: ArtiGraspHandEnv(stage=1, **ag),
                                  [(12, {"kind": "grasp"}, 20, 1.0), (13, {"kind": "articulate", "angle": 1.0}, 20, 2.0)]),
        "artigrasp_hand_stage2": (lambda: ArtiGraspHandEnv(stage=2, **ag), [(14, {"kind": "articulate"}, 20, 1.0),
                                                                            (15, {"kind": "grasp"}, 15, 0.5)]),
        "artigrasp_parallel_default": (lambda: artigrasp_v0.parallel_env(**ag),
                                       [(16, {"references": both}, 25, 1.0), (17, {}, 20, 3.0)]),
        "artigrasp_parallel_hold_motion": (
            lambda: artigrasp_v0.parallel_env(**ag),
            [(18, {"roles": {"left_hand": "hold_static", "right_hand": "articulate"}}, 20, 1.0),
             (19, {"roles": {"left_hand": "motion", "right_hand": "grasp"}, "references": both}, 25, 0.5)]),
        "artigrasp_parallel_ablations": (
            lambda: artigrasp_v0.parallel_env(fixed_base=True, wrist_guidance=False, articulation_info=False, **ag),
            [(20, {"roles": {"left_hand": "grasp", "right_hand": "grasp"}}, 20, 1.0),
             (21, {"roles": {"left_hand": "articulate", "right_hand": "hold_static"}}, 20, 1.0)]),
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
    parallel = hasattr(env, "possible_agents")
    try:
        for seed, options, steps, scale in episodes:
            obs, info = env.reset(seed=seed, options=options)
            if parallel:  # both hands: the state (both observations), the infos' keys per agent
                obs, info = env.state(), {f"{a}/{key}": info[a][key] for a in env.possible_agents for key in info[a]}
            rows["obs"].append(obs), rows["info"].append(_numeric_info(info)), rows["qpos"].append(env.data.qpos.copy())
            rows["reward"].append((np.nan, np.nan) if parallel else np.nan)
            rows["done"].append((False,) * (4 if parallel else 2))
            for _ in range(steps):
                if parallel:
                    actions = {a: (scale * rng.uniform(-1, 1, 51)).astype(np.float32) for a in env.agents}
                    obs, reward, terminated, truncated, info = env.step(actions)
                    agents = env.possible_agents
                    obs, info = env.state(), {f"{a}/{key}": info[a][key] for a in agents for key in info[a]}
                    reward = [reward[a] for a in agents]
                    done = [flag[a] for a in agents for flag in (terminated, truncated)]
                else:
                    action = (scale * rng.uniform(-1, 1, env.action_space.shape)).astype(np.float32)
                    obs, reward, terminated, truncated, info = env.step(action)
                    done = (terminated, truncated)
                rows["obs"].append(obs), rows["info"].append(_numeric_info(info))
                rows["qpos"].append(env.data.qpos.copy())
                rows["reward"].append(reward), rows["done"].append(done)
                if any(done):
                    break
    finally:
        env.close()
    return {k: np.array(v) for k, v in rows.items()}


if __name__ == "__main__":
    if "--write" not in sys.argv:
        sys.exit("usage: python tests/recorded_episodes.py --write   (overwrites " + str(FILE) + ")")
    if not REFERENCES.exists():
        save_references(REFERENCES, _pick_from_bundled())
    if not ARTIGRASP_REFERENCES.exists():
        save_references(ARTIGRASP_REFERENCES, _artigrasp_pick())
    arrays = {f"{name}/{k}": v for name in cases() for k, v in run(name).items()}
    np.savez_compressed(FILE, **arrays)
    print(f"{FILE}: {len(cases())} cases, {FILE.stat().st_size / 1024:.0f} KiB")
