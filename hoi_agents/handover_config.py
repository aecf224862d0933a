"""Typed configuration of the handover agent's training (SPEC §3 "Agent"): the task's env, the TD3 + BC
hyper-parameters, stage 1's episode recipe, the network sizes and the run.

Defaults are SPEC's values where SPEC gives one (γ 0.95, τ 1e-4, lr 3e-4 / encoders 1e-3, policy
delay 2, explore ratio 0.5, 70% random starts 0.2–0.5 m from the object, 3–15 expert steps, DAgger
5 < step < 12 with p 0.5, DART ±0.04 m / ±0.2 rad); the rest (batch, buffer, noise, episode cap,
update ratio) are marked as this project's. The networks default to ``CPU_SIZES`` (what this
machine trains in hours); the preset ``spec`` (``hoi train handover --preset spec``) gives SPEC's
sizes. Every field is a flag of ``hoi train handover`` (``--td3.tau 5e-3 --stage1.dagger-p 0 ...``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, ClassVar

from hoi_agents.config import get
from hoi_agents.handover_sizes import CPU_SIZES, NetSizes
from hoi_gym import checks
from hoi_gym.envs.handover import CAMERA_SIZE
from hoi_gym.human.sets import SPLIT_KINDS, SUBSETS, load_handover_set


@dataclass(frozen=True)
class HandoverTask:
    """The env of a handover run: ``HOI/Handover-v0``'s scenes and wrist camera, sequential (stage 1:
    the human static at its final frame); its other options keep their defaults."""

    GYM_ID: ClassVar[str] = "HOI/Handover-v0"

    collection: str = "ycb"          # the bundled handover set
    split: str = "s0"                # scene split: s0 (seen), s1 subjects, s2 handedness, s3 objects
    subset: str = "train"            # train, val, test or all of the split
    scenes: tuple[int, ...] = ()     # only these scenes (indices into the subset; empty: all of it)
    camera_size: int = CAMERA_SIZE   # wrist-camera pixels per side

    def env_id(self) -> str:
        return self.GYM_ID

    def env_kwargs(self) -> dict:
        """HandoverEnv's kwargs (the scenes loaded when ``scenes`` picks some: ValueError for an index
        outside the subset)."""
        kwargs = {"setting": "sequential", "camera_size": self.camera_size}
        if not self.scenes:
            return {**kwargs, "collection": self.collection, "split": self.split, "subset": self.subset}
        every = load_handover_set(self.collection, self.split, self.subset)
        return {**kwargs, "scenes": [every[checks.check_index("env.scenes", i, len(every))] for i in self.scenes]}

    def validate(self, spell: Callable[[str], str] = str) -> None:
        checks.check_choice(spell("split"), self.split, SPLIT_KINDS)
        checks.check_choice(spell("subset"), self.subset, (*SUBSETS, "all"))
        if not all(isinstance(i, int) and i >= 0 for i in self.scenes):
            raise ValueError(f"{spell('scenes')} must be scene indices (integers >= 0), got {self.scenes!r}")
        checks.check_int(spell("camera_size"), self.camera_size, 1)


@dataclass(frozen=True)
class TD3Params:
    """TD3 + BC (SPEC §3 "Agent" unless marked)."""

    gamma: float = 0.95              # discount
    tau: float = 1e-4                # target-network soft-update rate per actor step: slow tracking (the
                                     # targets follow over ~1 / tau = 10,000 actor steps)
    lr: float = 3e-4                 # Adam learning rate of the MLPs and heads
    encoder_lr: float = 1e-3         # Adam learning rate of the PointNet++ encoders
    policy_delay: int = 2            # critic steps per actor step and target update
    bc_weight: float = 0.9           # lambda: actor loss lambda L_BC + (1 - lambda) L_DDPG (SPEC: the RL term
                                     # 0.1 in stage 1, then 0.2); 1: behaviour cloning alone
    aux_weight: float = 1.0          # weight of the actor's auxiliary grasp-goal loss (SPEC: L_AUX unweighted,
                                     # in pretraining, i.e. stage 1; 0: off)
    policy_noise: float = 0.2        # TD3's target-policy noise std, action units (TorchRL's default; not SPEC)
    noise_clip: float = 0.5          # its clip (TorchRL's default; not SPEC)
    explore_noise: float = 0.1       # Gaussian std on the actor's actions in RL episodes, action units (not SPEC)
    batch_size: int = 32             # transitions per update (not SPEC: sized for this CPU)
    buffer_size: int = 20_000        # replay-buffer capacity in transitions (not SPEC; ~10 KB each at 256 points)
    update_ratio: float = 1.0        # gradient updates per collected transition (not SPEC)


@dataclass(frozen=True)
class Stage1Params:
    """Stage 1's episodes (SPEC §3: sequential, the human static at its final frame, expert = the planner)."""

    explore_ratio: float = 0.5       # share of RL episodes; the others are expert episodes with DART
    random_start: float = 0.7        # share of episodes from a random arm start; the others start at home
    start_near: float = 0.2          # random starts: least end-effector distance from the object [m]
    start_far: float = 0.5           # ... and the largest [m]
    expert_steps_min: int = 3        # RL episodes begin with min..max expert steps (uniform, both included)
    expert_steps_max: int = 15
    dagger_after: int = 5            # DAgger: RL steps with dagger_after < step < dagger_before get the
    dagger_before: int = 12          # expert's label with probability dagger_p (steps counted from 0)
    dagger_p: float = 0.5
    dart_translation: float = 0.04   # DART on expert episodes: uniform noise per axis [m]
    dart_rotation: float = 0.2       # ... and per Euler angle [rad]
    dart_steps: int = 8              # ... on the episode's first dart_steps steps, after which the expert
                                     # closes in on its grasp undisturbed (not SPEC: DART on every step keeps it
                                     # from ever reaching the standoff tolerance, so no expert episode grasped)
    max_steps: int = 30              # approach steps before an episode is cut (truncated, not terminal; not
                                     # SPEC: the expert needs 5-15)


@dataclass
class TD3BCConfig:
    """One stage-1 TD3 + BC run of the handover agent: env, TD3 + BC, stage 1, network sizes, length, seed."""

    env: HandoverTask = field(default_factory=HandoverTask)  # the task's env config (hoi_agents.registry)
    td3: TD3Params = field(default_factory=TD3Params)
    stage1: Stage1Params = field(default_factory=Stage1Params)
    net: NetSizes = field(default_factory=lambda: CPU_SIZES)  # network sizes (--preset spec: SPEC's)
    proprio: bool = False            # arm joints, gripper width and end-effector pose join the embedding
    iterations: int = 1000           # train until this many iterations, one episode each (on --resume: the new total)
    seed: int = 0                    # seeds the agent, each episode and each iteration's updates
    torch_threads: int = 1           # learner threads
    checkpoint_every: int = 10       # iterations between checkpoints (with the replay buffer)
    eval_every: int = 0              # iterations between evaluations of the actor on the run's scenes (0: none)

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """ValueError naming every field outside its domain as ``spell(dotted name)``, then the env's
        and the network sizes' checks."""
        bad = [f"{spell(name)} {message}, got {get(self, name)!r}" for name, ok, message in _CHECKS if not ok(self)]
        if bad:
            raise ValueError("; ".join(bad))
        self.env.validate(lambda name: spell(f"env.{name}"))
        self.net.validate(lambda name: spell(f"net.{name}"))


def _share(value) -> bool:
    return isinstance(value, (int, float)) and 0.0 <= value <= 1.0


_CHECKS = (
    ("iterations", lambda c: c.iterations > 0, "must be positive"),
    ("torch_threads", lambda c: c.torch_threads > 0, "must be positive"),
    ("checkpoint_every", lambda c: c.checkpoint_every > 0, "must be positive"),
    ("eval_every", lambda c: c.eval_every >= 0, "must be 0 or positive"),
    ("td3.gamma", lambda c: 0 < c.td3.gamma <= 1, "must be in (0, 1]"),
    ("td3.tau", lambda c: 0 < c.td3.tau <= 1, "must be in (0, 1]"),
    ("td3.lr", lambda c: c.td3.lr > 0, "must be positive"),
    ("td3.encoder_lr", lambda c: c.td3.encoder_lr > 0, "must be positive"),
    ("td3.policy_delay", lambda c: c.td3.policy_delay > 0, "must be positive"),
    ("td3.bc_weight", lambda c: _share(c.td3.bc_weight), "must be in [0, 1]"),
    ("td3.aux_weight", lambda c: c.td3.aux_weight >= 0, "must be 0 or positive"),
    ("td3.policy_noise", lambda c: c.td3.policy_noise >= 0, "must be 0 or positive"),
    ("td3.noise_clip", lambda c: c.td3.noise_clip >= 0, "must be 0 or positive"),
    ("td3.explore_noise", lambda c: c.td3.explore_noise >= 0, "must be 0 or positive"),
    ("td3.batch_size", lambda c: c.td3.batch_size > 0, "must be positive"),
    ("td3.buffer_size", lambda c: c.td3.buffer_size >= c.td3.batch_size, "must be at least td3.batch_size"),
    ("td3.update_ratio", lambda c: c.td3.update_ratio >= 0, "must be 0 or positive"),
    ("stage1.explore_ratio", lambda c: _share(c.stage1.explore_ratio), "must be in [0, 1]"),
    ("stage1.random_start", lambda c: _share(c.stage1.random_start), "must be in [0, 1]"),
    ("stage1.start_near", lambda c: c.stage1.start_near > 0, "must be positive"),
    ("stage1.start_far", lambda c: c.stage1.start_far >= c.stage1.start_near, "must be at least stage1.start_near"),
    ("stage1.expert_steps_min", lambda c: c.stage1.expert_steps_min >= 0, "must be 0 or positive"),
    ("stage1.expert_steps_max", lambda c: c.stage1.expert_steps_max >= c.stage1.expert_steps_min,
     "must be at least stage1.expert_steps_min"),
    ("stage1.dagger_after", lambda c: c.stage1.dagger_after >= -1, "must be -1 or more"),
    ("stage1.dagger_before", lambda c: c.stage1.dagger_before > c.stage1.dagger_after,
     "must be above stage1.dagger_after"),
    ("stage1.dagger_p", lambda c: _share(c.stage1.dagger_p), "must be in [0, 1]"),
    ("stage1.dart_translation", lambda c: c.stage1.dart_translation >= 0, "must be 0 or positive"),
    ("stage1.dart_rotation", lambda c: c.stage1.dart_rotation >= 0, "must be 0 or positive"),
    ("stage1.dart_steps", lambda c: c.stage1.dart_steps >= 0, "must be 0 or positive"),
    ("stage1.max_steps", lambda c: c.stage1.max_steps > 0, "must be positive"),
)

# `hoi train handover --preset NAME`: a new run's defaults, before the flags given
PRESETS: dict[str, Callable[[TD3BCConfig], TD3BCConfig]] = {
    "cpu": lambda cfg: cfg,  # the defaults: CPU_SIZES (hoi_agents.handover_models says what is shrunk)
    "spec": lambda cfg: dataclasses.replace(cfg, net=NetSizes()),  # SPEC §3's network sizes and 1,024 points
}
