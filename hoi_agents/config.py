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

    side: str = "right"             # hand: right or left
    collection: str = "ycb"          # bundled reference set
    split: str = "train"             # reference split: train / test / all
    objects: tuple[str, ...] = ()    # restrict to these object names (empty: every object of the set)
    features: str = "dgrasp"         # "dgrasp" (Φ) or "raw" (w/o feature layer)
    goal_space: bool = True          # goal blocks of Φ (false: zeroed, the w/o goal-space ablation)
    contact_reward: bool = True      # contact reward r_c and the impulse term (false: the ablation)
    wrist_guidance: bool = True      # wrist PD target biased toward the label (false: the ablation)
    label_start_prob: float = 0.0    # curriculum: fraction of episodes starting at the label (0: reference)
    action_bound: float = 1.0        # action space [-b, b]^51; the reference leaves the network output unbounded
    start_pose: str = "pregrasp"     # episode start: the reference's pre-grasp ("pregrasp") or the open hand 10 cm back ("open")
    object_inertia: str = "real"     # object inertia: the mesh's ("real") or the reference's identity ("unit")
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
    epochs: int = 4                        # passes over each batch
    minibatches: int = 4                   # minibatches per epoch
    lr: float = 5e-4                       # initial Adam learning rate (> 0)
    desired_kl: float = 0.01               # adaptive-KL learning-rate schedule target
    gamma: float = 0.996                   # discount, in (0, 1]
    lmbda: float = 0.95                    # GAE lambda, in [0, 1]
    clip: float = 0.2                      # PPO ratio clip, also the value clip (> 0)
    value_coef: float = 0.5                # weight of the value loss
    entropy_coef: float = 0.0              # weight of the entropy bonus (0: none)
    max_grad_norm: float = 0.5             # gradient-norm clip
    obs_clip: float = 10.0                 # observations are normalized by running stats, then clipped
    reward_scale: float = 1.0              # rewards are multiplied by this for learning (logs stay unscaled)


@dataclass
class TrainConfig:
    """One training run: env, PPO, collection layout, length, seed, output."""

    env: EnvConfig = field(default_factory=EnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    iterations: int = 300             # train until this many PPO iterations (on --resume: the new total)
    steps_per_env: int = 195          # frames per env per update: one whole 195-step episode (reference)
    envs_per_worker: int = 8          # envs stepped in each collector process
    workers: int = 2                  # collector processes (1: collect in the learner's process)
    backend: str = "local"            # "local": processes on this machine; "ray": TorchRL's RayCollector
    ray_address: str = ""             # "ray": address of an existing cluster (empty: start a local instance)
    seed: int = 0                     # seeds the agent, the envs and each iteration's sampling
    torch_threads: int = 1            # learner threads: the update is small; more threads fight the workers
    checkpoint_every: int = 10        # iterations between checkpoints

    @property
    def frames_per_batch(self) -> int:
        return self.steps_per_env * self.envs_per_worker * max(self.workers, 1)


# (field, test, message) for the values with an obvious domain; the env's own kwargs are checked by
# the env itself (hoi_gym raises ValueError naming them)
_CHECKS = (
    ("iterations", lambda c: c.iterations > 0, "must be positive"),
    ("steps_per_env", lambda c: c.steps_per_env > 0, "must be positive"),
    ("envs_per_worker", lambda c: c.envs_per_worker > 0, "must be positive"),
    ("workers", lambda c: c.workers > 0, "must be positive"),
    ("backend", lambda c: c.backend in ("local", "ray"), "must be local or ray"),
    ("torch_threads", lambda c: c.torch_threads > 0, "must be positive"),
    ("checkpoint_every", lambda c: c.checkpoint_every > 0, "must be positive"),
    ("env.side", lambda c: c.env.side in ("right", "left"), "must be right or left"),
    ("env.features", lambda c: c.env.features in ("dgrasp", "raw"), "must be dgrasp or raw"),
    ("env.split", lambda c: c.env.split in ("train", "test", "all"), "must be train, test or all"),
    ("env.start_pose", lambda c: c.env.start_pose in ("pregrasp", "open"), "must be pregrasp or open"),
    ("env.object_inertia", lambda c: c.env.object_inertia in ("real", "unit"), "must be real or unit"),
    ("env.max_episode_steps", lambda c: c.env.max_episode_steps >= 0, "must be 0 (the env's own) or positive"),
    ("ppo.hidden", lambda c: len(c.ppo.hidden) > 0 and min(c.ppo.hidden) > 0, "needs one or more positive layer sizes"),
    ("ppo.init_std", lambda c: c.ppo.init_std > 0, "must be positive"),
    ("ppo.min_std", lambda c: 0 < c.ppo.min_std <= c.ppo.init_std, "must be positive and at most ppo.init_std"),
    ("ppo.epochs", lambda c: c.ppo.epochs > 0, "must be positive"),
    ("ppo.minibatches", lambda c: 0 < c.ppo.minibatches <= c.frames_per_batch, "must be positive and at most the frames per batch"),
    ("ppo.lr", lambda c: 0 < c.ppo.lr, "must be positive"),
    ("ppo.desired_kl", lambda c: c.ppo.desired_kl > 0, "must be positive"),
    ("ppo.gamma", lambda c: 0 < c.ppo.gamma <= 1, "must be in (0, 1]"),
    ("ppo.lmbda", lambda c: 0 <= c.ppo.lmbda <= 1, "must be in [0, 1]"),
    ("ppo.clip", lambda c: c.ppo.clip > 0, "must be positive"),
    ("ppo.value_coef", lambda c: c.ppo.value_coef >= 0, "must be 0 or positive"),
    ("ppo.entropy_coef", lambda c: c.ppo.entropy_coef >= 0, "must be 0 or positive"),
    ("ppo.max_grad_norm", lambda c: c.ppo.max_grad_norm > 0, "must be positive"),
    ("ppo.obs_clip", lambda c: c.ppo.obs_clip > 0, "must be positive"),
    ("ppo.reward_scale", lambda c: c.ppo.reward_scale > 0, "must be positive"),
)


def get(cfg: Any, name: str) -> Any:
    """The value of a dotted field name (``"ppo.gamma"``)."""
    for part in name.split("."):
        cfg = getattr(cfg, part)
    return cfg


def problems(cfg: "TrainConfig") -> list[tuple[str, str]]:
    """(dotted field, what is wrong) for each value of ``cfg`` outside its domain (NaN included)."""
    return [(name, f"{message}, got {get(cfg, name)!r}") for name, ok, message in _CHECKS if not ok(cfg)]


def differences(old: Any, new: Any, ignore: tuple[str, ...] = ()) -> list[tuple[str, Any, Any]]:
    """(dotted field, old value, new value) for every leaf field that differs, except ``ignore``."""
    out = []
    for f in dataclasses.fields(old):
        a, b = getattr(old, f.name), getattr(new, f.name)
        if dataclasses.is_dataclass(a):
            out += [(f"{f.name}.{n}", x, y) for n, x, y in differences(a, b)
                    if f"{f.name}.{n}" not in ignore]
        elif a != b and f.name not in ignore:
            out.append((f.name, a, b))
    return out


def to_dict(cfg: Any) -> dict:
    """Nested plain dict (tuples become lists), for JSON and checkpoints."""
    return dataclasses.asdict(cfg)


_REMOVED = {"log_every"}  # fields that older checkpoints still hold; nothing read them
# fields added later, with the value that runs saved before them had (not today's default)
_ADDED = {EnvConfig: {"start_pose": "open"}}


def from_dict(cls: type, values: dict) -> Any:
    """Inverse of ``to_dict``; unknown keys raise ValueError naming them."""
    names = {f.name: f for f in dataclasses.fields(cls)}
    values = {**_ADDED.get(cls, {}), **{k: v for k, v in values.items() if k not in _REMOVED}}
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
