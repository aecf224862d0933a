"""Train stable-baselines3 PPO on ``HOI/DGrasp-v0``: hoi-gym as a plain Gymnasium env in a third-party library.

The env is created by id (``gymnasium.make("HOI/DGrasp-v0")``, through SB3's ``make_vec_env``), the
observations are normalised with ``VecNormalize`` (the feature layer is not normalised by the env), and
PPO collects one full episode (195 steps) per env and rollout. Afterwards the script saves the model
(``--out``) and the observation statistics next to it (``<out>_vecnormalize.pkl``; the policy needs
them), then plays one deterministic episode and prints its return and the final contact ratio.

    python examples/sb3_ppo_dgrasp.py --timesteps 20000 --n-envs 2 --out runs/sb3_ppo_dgrasp.zip

Needs ``pip install -e ".[agents,test]"`` (stable-baselines3 is pinned in the ``test`` extra).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

import hoi_gym  # noqa: F401  (registers HOI/*; spawned workers re-import this module, so they do too)

ENV_ID = "HOI/DGrasp-v0"
EPISODE_STEPS = 195  # the id's max_episode_steps


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=20_000, help="total environment steps to train for")
    parser.add_argument("--n-envs", type=int, default=2,
                        help="parallel envs (more than 1: one subprocess each, SubprocVecEnv)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/sb3_ppo_dgrasp.zip"), help="where to save the model")
    return parser.parse_args(argv)


def vecnormalize_path(model_path: Path) -> Path:
    """Where the observation statistics of the model saved at ``model_path`` go."""
    return model_path.with_name(model_path.stem + "_vecnormalize.pkl")


def train(args: argparse.Namespace) -> tuple[PPO, VecNormalize]:
    """Train PPO, save the model and the VecNormalize statistics; returns both (the envs closed)."""
    if args.n_envs > 1:
        vec_env_cls, vec_env_kwargs = SubprocVecEnv, dict(start_method="spawn")
    else:
        vec_env_cls, vec_env_kwargs = DummyVecEnv, None
    venv = make_vec_env(ENV_ID, n_envs=args.n_envs, seed=args.seed,
                        vec_env_cls=vec_env_cls, vec_env_kwargs=vec_env_kwargs)
    venv = VecNormalize(venv, norm_obs=True, norm_reward=False, clip_obs=10.0)
    model = PPO(
        "MlpPolicy", venv,
        n_steps=EPISODE_STEPS,  # one episode per env and rollout
        batch_size=65,  # 195 = 3 x 65: whole mini-batches for any --n-envs
        policy_kwargs=dict(net_arch=[128, 128], activation_fn=torch.nn.LeakyReLU),
        seed=args.seed, device="cpu", verbose=1,
    )
    model.learn(total_timesteps=args.timesteps)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    model.save(args.out)
    venv.save(vecnormalize_path(args.out))
    venv.close()
    return model, venv


def evaluate(model: PPO, obs_stats: VecNormalize, seed: int) -> tuple[float, float]:
    """One deterministic episode in a fresh env; returns (episode return, final info["contact_ratio"])."""
    env = gym.make(ENV_ID)
    obs, info = env.reset(seed=seed)
    episode_return, done = 0.0, False
    while not done:
        action, _ = model.predict(obs_stats.normalize_obs(obs), deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        episode_return += float(reward)
        done = terminated or truncated
    env.close()
    return episode_return, float(info["contact_ratio"])


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    # A 2 x 128 MLP gains nothing from intra-op threads; with the default (one per core) the threads
    # fight the env workers and anything else on the machine (7x slower measured on a busy 2-core box).
    torch.set_num_threads(1)
    model, obs_stats = train(args)
    print(f"saved model: {args.out} (observation statistics: {vecnormalize_path(args.out)})")
    episode_return, contact_ratio = evaluate(model, obs_stats, seed=args.seed + 10_000)
    print(f"evaluation episode return: {episode_return:.4f}")
    print(f"evaluation final contact_ratio: {contact_ratio:.4f}")
    if not np.isfinite(episode_return):
        raise SystemExit("the evaluation return is not finite")


if __name__ == "__main__":
    main()
