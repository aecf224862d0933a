"""Typed training configuration: the D-Grasp environment choice and the PPO hyper-parameters.

Defaults are the D-Grasp reference values (SPEC §1, "PPO (reference)"); every field is overridable
from the CLI (``hoi train dgrasp --ppo.lr 3e-4 ...``, see ``hoi_agents.cli``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any


@dataclass
class EnvConfig:
    """Which D-Grasp environment to train on: kwargs of ``HOI/DGrasp-v0`` (``hoi_gym.envs.dgrasp``)."""

    side: str = "right"
    collection: str = "ycb"          # bundled reference set
    split: str = "train"             # reference split: train / test / all
    objects: tuple[str, ...] = ()    # restrict to these object names (empty: every object of the set)
    features: str = "dgrasp"         # "dgrasp" (Φ) or "raw" (w/o feature layer)
    goal_space: bool = True
    contact_reward: bool = True
    wrist_guidance: bool = True
    label_start_prob: float = 0.0    # curriculum: fraction of episodes starting at the label (0: reference)
    action_bound: float = 1.0        # action space [-b, b]^51; the reference leaves the network output unbounded
    flat: bool = False               # Flat-RL: HOI/DGraspMotion-v0 with the wrist learned (no phase split)
    max_episode_steps: int = 0       # 0: the env id's own episode length (195; Flat-RL 234)
    gym_id: str = ""                 # any other Gymnasium id instead (e.g. Pendulum-v1, to check a setup);
                                     # the D-Grasp fields above then do not apply


@dataclass
class PPOConfig:
    """PPO hyper-parameters (D-Grasp reference defaults)."""

    hidden: tuple[int, ...] = (128, 128)   # MLP of actor and critic, LeakyReLU
    init_std: float = 1.0                  # Gaussian std at init (the reference parameterizes std directly)
    min_std: float = 0.2                   # std floor
    epochs: int = 4
    minibatches: int = 4
    lr: float = 5e-4
    desired_kl: float = 0.01               # adaptive-KL learning-rate schedule target
    gamma: float = 0.996
    lmbda: float = 0.95
    clip: float = 0.2
    value_coef: float = 0.5
    entropy_coef: float = 0.0
    max_grad_norm: float = 0.5
    obs_clip: float = 10.0                 # observations are normalized by running stats, then clipped
    reward_scale: float = 1.0              # rewards are multiplied by this for learning (logs stay unscaled)


@dataclass
class TrainConfig:
    """One training run: env, PPO, collection layout, length, seed, output."""

    env: EnvConfig = field(default_factory=EnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    iterations: int = 300
    steps_per_env: int = 195          # frames per env per update: one whole 195-step episode (reference)
    envs_per_worker: int = 8
    workers: int = 2                  # collector processes (1: collect in the learner's process)
    backend: str = "local"            # "local": processes on this machine; "ray": TorchRL's RayCollector
    ray_address: str = ""             # "ray": address of an existing cluster (empty: start a local instance)
    seed: int = 0
    torch_threads: int = 1            # learner threads: the update is small; more threads fight the workers
    checkpoint_every: int = 10        # iterations between checkpoints
    log_every: int = 1

    @property
    def frames_per_batch(self) -> int:
        return self.steps_per_env * self.envs_per_worker * max(self.workers, 1)


def to_dict(cfg: Any) -> dict:
    """Nested plain dict (tuples become lists), for JSON and checkpoints."""
    return dataclasses.asdict(cfg)


def from_dict(cls: type, values: dict) -> Any:
    """Inverse of ``to_dict``; unknown keys raise ValueError naming them."""
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(values) - set(names)
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown config keys {sorted(unknown)}")
    kwargs = {}
    for name, value in values.items():
        f = names[name]
        if dataclasses.is_dataclass(f.default_factory if f.default_factory is not dataclasses.MISSING else None):
            kwargs[name] = from_dict(f.default_factory, value)
        elif isinstance(value, list):
            kwargs[name] = tuple(value)
        else:
            kwargs[name] = value
    return cls(**kwargs)
