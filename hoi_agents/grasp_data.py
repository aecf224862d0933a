"""The grasp predictor's data (SPEC §3: "trained offline on pre-grasp poses with noise, labelled by
executing the forward grasp in simulation"), torch-free.

Per scene (:func:`label_scene`), sequential with the human static at its final frame: the expert
plans its grasp from home; :func:`noisy_poses` draws poses around the plan's standoff (near and
farther, by the noise scale drawn per pose); each
reachable one (:meth:`hoi_gym.envs.handover_starts.ArmStartSampler.reach`: IK from home, no robot
link touching anything) is labelled by :func:`label_pose`: the episode reset with the arm there, its
first observation kept, then the grasp phase (:func:`hoi_gym.envs.handover.grasp_and_retreat`) run;
the label is whether the episode ends in success. With an ``actor`` (not SPEC: DAgger for the
predictor), its own approaches are labelled too (:func:`actor_poses`): on the scene, from home and
from stage-1 random starts, the arm joints of every ``every``-th step; the policy is then asked where
*it* goes, not only around the expert's grasp (the BC actor reaches grasps 0.1 m and 1–2.6 rad from
the expert's, results/NOTES.md). A scene's samples are drawn from the generator
seeded by (seed, scene), so a chunk written per scene (:func:`save_chunk`) is the same whenever it
is made, and an interrupted run makes only the missing ones.

A chunk (npz): ``points`` (n, 1024, 5) float32 (the observation's), ``label`` (n,) bool, ``offset``
(n, 6: the pose's position offset [m] and rotation vector [rad] from the standoff, in the standoff's
frame; NaN for an actor's pose), ``status`` (n,) str, ``source`` (n,) str ('standoff' or 'actor'), ``scene`` () int; ``drawn`` () int: poses drawn, reachable or not.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym import checks
from hoi_gym.envs.handover import HandoverEnv, grasp_and_retreat
from hoi_gym.envs.handover_starts import ArmStartSampler
from hoi_gym.robot.panda import JOINT_LIMITS
from hoi_gym.experts import HandoverExpert
from hoi_gym.io import read_npz, save_npz_atomic

CHUNK = "scene-{:04d}.npz"
SOURCES = ("standoff", "actor")
_JOINT_LOW, _JOINT_HIGH = np.array(JOINT_LIMITS).T  # (7,) each [rad]


def noisy_poses(pos: np.ndarray, rot: np.ndarray, scale: np.ndarray, rng: np.random.Generator, pos_noise: float,
                rot_noise: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One pose around the world pose (pos (3,), rot (3, 3)) per entry of ``scale`` (n,): offsets (n, 6)
    drawn Gaussian (position std ``scale`` × ``pos_noise`` [m], rotation vector std ``scale`` ×
    ``rot_noise`` [rad], per axis, in the pose's own frame) and the world positions (n, 3) and
    rotations (n, 3, 3) they give."""
    std = np.asarray(scale, np.float64)[:, None] * np.repeat([[pos_noise, rot_noise]], 3, axis=1)
    offset = rng.normal(0.0, 1.0, std.shape) * std
    return offset, pos + offset[:, :3] @ rot.T, rot @ Rotation.from_rotvec(offset[:, 3:]).as_matrix()


def label_pose(env: HandoverEnv, scene: int, joints: np.ndarray, seed: int) -> tuple[dict, str]:
    """The first observation of an episode of ``scene`` (human static) reset with the arm at ``joints``
    (7,) [rad], and the status the grasp phase run from there ends with ('success' or the failures)."""
    obs, _ = env.reset(seed=seed, options={"scene": scene, "static_human": True, "arm": joints})
    info = grasp_and_retreat(env)[4]
    return obs, ("sim_unstable" if info["sim_unstable"] else info["status"])


def standoff(env: HandoverEnv, expert: HandoverExpert, scene: int, seed: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The world standoff pose (pos (3,), rot (3, 3)) of the expert's plan from home on ``scene``
    (human static); None when it finds no grasp. Leaves the env reset on the scene, the arm at home."""
    obs, _ = env.reset(seed=seed, options={"scene": scene, "static_human": True})
    expert.reset(env)
    expert.act(obs, env)
    plan = expert.plan
    if plan is None:
        return None
    return plan.standoff_pos, Rotation.from_quat(plan.standoff_quat, scalar_first=True).as_matrix()


def actor_poses(env: HandoverEnv, actor: Callable[[dict], np.ndarray], scene: int, seed: int, every: int,
                arm: np.ndarray | None = None) -> list[np.ndarray]:
    """The arm joints (7,) [rad] at every ``every``-th step (the first included) of an episode of
    ``scene`` (human static) in which ``actor(obs) -> action (6,)`` drives from ``arm`` (default home)
    until the episode ends; no grasp phase. Clipped to Franka's limits (the simulated joints' soft
    limits let them pass by a hair, which a reset refuses)."""
    options = {"scene": scene, "static_human": True} | ({} if arm is None else {"arm": arm})
    obs, _ = env.reset(seed=seed, options=options)
    env = env.unwrapped
    joints, done = [], False
    while not done:
        if env.steps % every == 0:
            joints.append(np.clip(env.data.qpos[env.panda.arm_qpos], _JOINT_LOW, _JOINT_HIGH))
        obs, _, terminated, truncated, _ = env.step(actor(obs))
        done = terminated or truncated
    return joints


def label_scene(env: HandoverEnv, expert: HandoverExpert, scene: int, n: int, seed: int, pos_noise: float,
                rot_noise: float, scales: tuple[float, ...] = (1.0,), reach: ArmStartSampler | None = None,
                actor: Callable[[dict], np.ndarray] | None = None, actor_env: HandoverEnv | None = None,
                actor_episodes: int = 1, actor_every: int = 3) -> dict[str, np.ndarray]:
    """The chunk of ``scene`` (module docstring): ``n`` noisy standoff poses, each pose's noise scaled
    by one of ``scales`` drawn uniformly, the reachable ones labelled; with ``actor``, the poses of
    its ``actor_episodes`` episodes in ``actor_env`` (the first from home, the others from random
    starts of ``reach``; default ``env``, whose timeout may cut them short) every ``actor_every``
    steps, labelled the same way."""
    scene = checks.check_index("scene", scene, len(env.scenes))
    n = checks.check_int("n", n, 1)
    actor_episodes, actor_every = checks.check_int("actor_episodes", actor_episodes, 1), checks.check_int(
        "actor_every", actor_every, 1)
    rng = np.random.default_rng([seed, scene])
    reach = reach or ArmStartSampler()
    poses: list[tuple[np.ndarray, np.ndarray, str]] = []  # (joints, offset, source)
    pose = standoff(env, expert, scene, int(rng.integers(2**31)))
    if pose is not None:
        offset, pos, rot = noisy_poses(*pose, rng.choice(scales, n), rng, pos_noise, rot_noise)
        starts = [reach.reach(env, p, r) for p, r in zip(pos, rot)]  # on the scene as the reset put it
        poses += [(joints, offset[k], SOURCES[0]) for k, joints in enumerate(starts) if joints is not None]
    if actor is not None:
        actor_env = actor_env or env
        for episode in range(actor_episodes):
            arm = None
            if episode:  # a random start on the scene as the last reset put it
                actor_env.reset(seed=int(rng.integers(2**31)), options={"scene": scene, "static_human": True})
                arm = reach(actor_env, rng)
                if arm is None:
                    continue
            visited = actor_poses(actor_env, actor, scene, int(rng.integers(2**31)), actor_every, arm)
            poses += [(joints, np.full(6, np.nan), SOURCES[1]) for joints in visited]
    points, labels, offsets, statuses, sources = [], [], [], [], []
    for joints, offset, source in poses:
        obs, status = label_pose(env, scene, joints, int(rng.integers(2**31)))
        points.append(obs["points"])
        labels.append(status == "success")
        offsets.append(offset)
        statuses.append(status)
        sources.append(source)
    return {"points": np.array(points, np.float32).reshape(-1, *env.observation_space["points"].shape),
            "label": np.array(labels, bool), "offset": np.array(offsets, np.float64).reshape(-1, 6),
            "status": np.array(statuses, dtype=str), "source": np.array(sources, dtype=str),
            "scene": np.array(scene), "drawn": np.array(n)}


def save_chunk(folder: Path, chunk: dict[str, np.ndarray]) -> Path:
    """Write a scene's chunk into ``folder`` atomically; returns its path."""
    path = Path(folder) / CHUNK.format(int(chunk["scene"]))
    save_npz_atomic(path, chunk)
    return path


def load_chunk(folder: Path, scene: int) -> dict[str, np.ndarray] | None:
    """The chunk of ``scene`` in ``folder``, None if it is not there yet."""
    path = Path(folder) / CHUNK.format(scene)
    return read_npz(path, "grasp-predictor data chunk") if path.exists() else None
