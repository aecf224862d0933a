"""Typed training configuration: the task's env, the PPO and TD3 hyper-parameters and the runs.

The env part is the env family's own config, ``hoi_gym.envs.dgrasp_config.DGraspConfig`` (its fields,
defaults and checks, not restated here), extended by the agent's selectors in ``DGraspTask``.
PPO's defaults (``TrainConfig``) are the D-Grasp reference values (SPEC §1, "PPO (reference)");
TD3's (``TD3RunConfig``, ``hoi train dgrasp --algo td3``) are Fujimoto et al.'s, with the noise
scaled to small residual actions. Every field is a flag of ``hoi train`` (``hoi train dgrasp
--ppo.lr 3e-4 --env.side left ...``, ``--td3.noise ou``, see ``hoi_agents.cli``).
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, ClassVar

from hoi_gym import checks
from hoi_gym.envs.dgrasp import DGraspEnv
from hoi_gym.envs.dgrasp_config import MOTION_KWARGS, DGraspConfig
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv


@dataclass(frozen=True)
class DGraspTask(DGraspConfig):
    """The env of a D-Grasp run: every option of the family's DGraspConfig, plus what picks the env
    and its episodes, which are gym.make's arguments or the agent's, not options of the env (so
    they extend the config instead of living in it)."""

    ENVS: ClassVar[dict[str, type]] = {"HOI/DGrasp-v0": DGraspEnv, "HOI/DGraspMotion-v0": DGraspMotionEnv}

    episode: str = "grasp"           # 'grasp': HOI/DGrasp-v0 (the reference's 195 grasp steps on the table);
                                     # 'motion': HOI/DGraspMotion-v0 (grasp, the table drops, motion synthesis
                                     # to the goal: with goal_range 'hold', the success protocol's episode)
    episode_steps: int | None = None  # the grasp env's own limit; none: the TimeLimit (max_episode_steps)
                                      # ends the episodes, as for gym.make("HOI/DGrasp-v0")
    objects: tuple[str, ...] = ()    # restrict to these object names (empty: every object of the set)
    reference_file: str = ""         # a references file with train / test splits (hoi_gym.grasps.save_references)
                                     # instead of the bundled collection
    label_noise: float = 0.0         # every label perturbed (hoi_gym.grasps.perturb at this scale, seeded by its index
                                     # in its split, as scripts/evaluate_baselines.py --perturb): labels as imperfect
                                     # as the thesis' motion capture (scale 1: Label+PD 0.75 -> 0.35 on test); 0: none
    stratified: bool = False         # each env holds one label, every label in the same number of envs, so every
                                     # batch covers every label (the reference's per-object batches); else each
                                     # episode draws its label at random
    max_episode_steps: int = 0       # gym.make's TimeLimit: 0 the id's own (195; Flat-RL 234)
    gym_id: str = ""                 # any other Gymnasium id instead (e.g. Pendulum-v1, to check a setup);
                                     # the D-Grasp fields above then do not apply

    def env_id(self) -> str:
        """The Gymnasium id the run trains on: ``gym_id``, else D-Grasp's (the motion env for the
        motion episode and Flat-RL)."""
        return self.gym_id or ("HOI/DGraspMotion-v0" if self.motion_env else "HOI/DGrasp-v0")

    @property
    def motion_env(self) -> bool:
        """Whether the run trains on HOI/DGraspMotion-v0 (``episode`` 'motion', or Flat-RL)."""
        return self.episode == "motion" or self.flat

    def env_kwargs(self, index: int | None = None) -> dict:
        """gym.make's kwargs for ``env_id()``: the env's options from this config, ``references``
        when ``objects`` or ``reference_file`` choose them, ``max_episode_steps`` when set. With
        ``stratified``, env ``index`` of a run holds only label ``index`` mod the number of labels
        (None: all of them)."""
        limit = {"max_episode_steps": self.max_episode_steps} if self.max_episode_steps else {}
        if self.gym_id:
            return limit
        kwargs = self.ENVS[self.env_id()].config_kwargs(self)
        stratify = self.stratified and index is not None
        if self.objects or self.reference_file or stratify or self.label_noise:
            refs = self.references(self.split)
            kwargs["references"] = [refs[index % len(refs)]] if stratify else refs
        return {**kwargs, **limit}

    def references(self, split: str) -> list:
        """The references of the side in ``split``, of ``reference_file`` or else the bundled
        collection, perturbed by ``label_noise`` (reference i of the split with seed i, before the
        selection), restricted to ``objects`` when given (an object without references there, or a
        file without references of the side, raises ValueError)."""
        from hoi_gym.grasps import load_reference_set, load_references, perturb

        if self.reference_file:
            refs = [r for r in load_references(self.reference_file, split) if r.side == self.side]
            if not refs:
                raise ValueError(f"{self.reference_file} holds no {split} references of the {self.side} hand")
        else:
            refs = load_reference_set(self.collection, self.side, split)
        if self.label_noise:
            refs = [perturb(r, self.label_noise, seed=i) for i, r in enumerate(refs)]
        if not self.objects:
            return refs
        refs = [r for r in refs if r.object_name in self.objects]
        missing = set(self.objects) - {r.object_name for r in refs}
        if missing:
            raise ValueError(f"no {split} references of {self.collection!r} for objects {sorted(missing)}")
        return refs

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """DGraspConfig's checks, the selectors', and that no option is set for the env the run
        does not train on (the motion env's on the grasp env; episode_steps on the motion env)."""
        super().validate(spell)
        checks.check_choice(spell("episode"), self.episode, ("grasp", "motion"))
        if not isinstance(self.objects, tuple) or not all(isinstance(o, str) for o in self.objects):
            raise TypeError(f"{spell('objects')} must be a tuple of object names, got {self.objects!r}")
        checks.check_int(spell("max_episode_steps"), self.max_episode_steps, 0)
        checks.check_bool(spell("stratified"), self.stratified)
        checks.check_in_range(spell("label_noise"), self.label_noise, 0.0, 10.0)
        if not isinstance(self.reference_file, str):
            raise TypeError(f"{spell('reference_file')} must be a path (str), got {self.reference_file!r}")
        if self.reference_file and not Path(self.reference_file).is_file():
            raise ValueError(f"{spell('reference_file')}: no such file {self.reference_file!r}")
        if not isinstance(self.gym_id, str):
            raise TypeError(f"{spell('gym_id')} must be a Gymnasium id (str), got {self.gym_id!r}")
        default = DGraspTask()
        for name in () if self.gym_id else ("episode_steps",) if self.motion_env else MOTION_KWARGS:
            if getattr(self, name) != getattr(default, name):
                raise ValueError(f"{spell(name)} is not an option of {self.env_id()}, the env this run trains on")


DEMONSTRATIONS = ("none", "scripted")  # PPOConfig.demos' choices


@dataclass
class PPOConfig:
    """PPO hyper-parameters (D-Grasp reference defaults)."""

    hidden: tuple[int, ...] = (128, 128)   # MLP of actor and critic, LeakyReLU
    init_std: float = 1.0                  # Gaussian std at init (the reference parameterizes std directly)
    min_std: float = 0.2                   # std floor
    epochs: int = 4                        # passes over each batch
    minibatches: int = 4                   # minibatches per epoch
    lr: float = 5e-4                       # initial Adam learning rate (> 0)
    lr_schedule: str = "adaptive"          # 'adaptive': the reference's adaptive-KL schedule; 'fixed': lr throughout
    desired_kl: float = 0.01               # adaptive-KL learning-rate schedule target
    gamma: float = 0.996                   # discount, in (0, 1]
    lmbda: float = 0.95                    # GAE lambda, in [0, 1]
    clip: float = 0.2                      # PPO ratio clip, also the value clip (> 0)
    clip_value: bool = True                # clip the value update to ±clip around the batch's values (reference)
    value_coef: float = 0.5                # weight of the value loss
    entropy_coef: float = 0.0              # weight of the entropy bonus (0: none)
    max_grad_norm: float = 0.5             # gradient-norm clip
    obs_clip: float = 10.0                 # observations are normalized by running stats, then clipped
    reward_scale: float = 1.0              # rewards are multiplied by this for learning (logs stay unscaled)
    demos: str = "none"                    # 'scripted': a DAPG-style BC term toward a scripted controller's
                                           # succeeding episodes (D-Grasp: approach+close; ArtiGrasp stages 1-2:
                                           # D-Grasp-adapted) (not the reference's); 'none': its PPO
    demo_seeds: int = 4                    # 'scripted': episodes per train reference (reset noise), the held kept
    bc_weight: float = 1.0                 # weight of the BC term, mean (μ(s) - a)², at iteration 0
    bc_decay: float = 0.99                 # the weight's factor per iteration (DAPG's λ1)
    bc_pretrain: int = 300                 # a new run's warm start: epochs of the BC term alone (DAPG's)
    demo_dagger: int = 0                   # then this many DAgger rounds: the policy's own states on every train
                                           # reference (demo_seeds each), labelled by the controller, added, refitted
    critic_warmup: int = 0                 # the first this many iterations train the critic alone (actor and
                                           # normalizer kept), so a warm-started actor meets a fitted critic (ours)
    update_norm: bool = True               # the observation normalizer takes every batch's statistics (reference);
                                           # false: it keeps its start's (a warm start's demonstrations') (ours)


@dataclass
class RunLayout:
    """What every collecting run holds (D-Grasp's PPO and TD3, ArtiGrasp's PPO): its length, the
    collection layout, the seed and the checkpoint interval."""

    iterations: int = 300             # train until this many iterations (on --resume: the new total)
    steps_per_env: int = 195          # frames per env per iteration: one whole 195-step episode (reference)
    envs_per_worker: int = 8          # envs stepped in each collector process
    workers: int = 2                  # collector processes (1: collect in the learner's process)
    seed: int = 0                     # seeds the agent, the envs and each iteration's sampling (noise, batches)
    torch_threads: int = 1            # learner threads: the update is small; more threads fight the workers
    checkpoint_every: int = 10        # iterations between checkpoints (TD3: with the replay buffer)

    @property
    def frames_per_batch(self) -> int:
        return self.steps_per_env * self.envs_per_worker * max(self.workers, 1)


@dataclass
class DGraspRun(RunLayout):
    """What a D-Grasp run of either trainer (PPO, TD3) holds besides its algorithm's fields: the
    task's env, the collection layout, length, seed, checkpoints and the success evaluation."""

    env: DGraspTask = field(default_factory=DGraspTask)  # the task's env config (hoi_agents.registry)
    eval_every: int = 20              # iterations between success evaluations on the held-out slice (0: none)
    eval_references: int = 12         # the slice: this many test references of the run's objects, evenly spread
    eval_seeds: int = 1               # episodes per reference of the slice, each from other reset noise


@dataclass
class TrainConfig(DGraspRun):
    """One PPO training run: PPO's hyper-parameters and collection backend on a D-Grasp run."""

    ppo: PPOConfig = field(default_factory=PPOConfig)
    backend: str = "local"            # "local": processes on this machine; "ray": TorchRL's RayCollector
    ray_address: str = ""             # "ray": address of an existing cluster (empty: start a local instance)

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """ValueError naming every run and PPO field outside its domain as ``spell(dotted name)``
        (default: the name; the CLI: its flag), then the env's checks (ValueError / TypeError)."""
        validate_run(self, _CHECKS, spell)


def validate_run(cfg: Any, run_checks: tuple, spell: Callable[[str], str]) -> None:
    """The checks of a D-Grasp run config ``cfg`` (TrainConfig, TD3RunConfig): ValueError naming
    every field of ``run_checks`` outside its domain, then the env's checks, then that a stratified
    run's envs split evenly over the labels."""
    bad = [f"{spell(name)} {message}, got {get(cfg, name)!r}" for name, ok, message in run_checks if not ok(cfg)]
    if bad:
        raise ValueError("; ".join(bad))
    cfg.env.validate(lambda name: spell(f"env.{name}"))
    if isinstance(cfg.env, DGraspTask) and cfg.env.stratified and not cfg.env.gym_id:
        labels, envs = len(cfg.env.references(cfg.env.split)), cfg.envs_per_worker * cfg.workers
        if envs % labels:
            raise ValueError(f"{spell('env.stratified')} puts every label in the same number of envs: the "
                             f"{envs} envs ({spell('workers')} x {spell('envs_per_worker')}) must be a multiple "
                             f"of the {labels} labels, e.g. {spell('envs_per_worker')} "
                             f"{labels // math.gcd(labels, cfg.workers)}")


# (field, test, message) for the values of a run's layout with an obvious domain (RunLayout's)
LAYOUT_CHECKS = (
    ("iterations", lambda c: c.iterations > 0, "must be positive"),
    ("steps_per_env", lambda c: c.steps_per_env > 0, "must be positive"),
    ("envs_per_worker", lambda c: c.envs_per_worker > 0, "must be positive"),
    ("workers", lambda c: c.workers > 0, "must be positive"),
    ("torch_threads", lambda c: c.torch_threads > 0, "must be positive"),
    ("checkpoint_every", lambda c: c.checkpoint_every > 0, "must be positive"),
)

# the same for D-Grasp's runs (PPO's and TD3's)
EVAL_CHECKS = (  # the success evaluation's fields (eval_every, eval_references, eval_seeds)
    ("eval_every", lambda c: c.eval_every >= 0, "must be 0 (no evaluation) or positive"),
    ("eval_references", lambda c: c.eval_references > 0, "must be positive"),
    ("eval_seeds", lambda c: c.eval_seeds > 0, "must be positive"),
)
_RUN_CHECKS = (*LAYOUT_CHECKS, *EVAL_CHECKS)

# PPO's fields (``ppo.*``) of a run with a ``ppo`` field
PPO_CHECKS = (
    ("ppo.hidden", lambda c: len(c.ppo.hidden) > 0 and min(c.ppo.hidden) > 0, "needs one or more positive layer sizes"),
    ("ppo.init_std", lambda c: c.ppo.init_std > 0, "must be positive"),
    ("ppo.min_std", lambda c: 0 < c.ppo.min_std <= c.ppo.init_std, "must be positive and at most ppo.init_std"),
    ("ppo.epochs", lambda c: c.ppo.epochs > 0, "must be positive"),
    ("ppo.minibatches", lambda c: 0 < c.ppo.minibatches <= c.frames_per_batch, "must be positive and at most the frames per batch"),
    ("ppo.lr", lambda c: 0 < c.ppo.lr, "must be positive"),
    ("ppo.lr_schedule", lambda c: c.ppo.lr_schedule in ("adaptive", "fixed"), "must be adaptive or fixed"),
    ("ppo.desired_kl", lambda c: c.ppo.desired_kl > 0, "must be positive"),
    ("ppo.gamma", lambda c: 0 < c.ppo.gamma <= 1, "must be in (0, 1]"),
    ("ppo.lmbda", lambda c: 0 <= c.ppo.lmbda <= 1, "must be in [0, 1]"),
    ("ppo.clip", lambda c: c.ppo.clip > 0, "must be positive"),
    ("ppo.clip_value", lambda c: isinstance(c.ppo.clip_value, bool), "must be true or false"),
    ("ppo.value_coef", lambda c: c.ppo.value_coef >= 0, "must be 0 or positive"),
    ("ppo.entropy_coef", lambda c: c.ppo.entropy_coef >= 0, "must be 0 or positive"),
    ("ppo.max_grad_norm", lambda c: c.ppo.max_grad_norm > 0, "must be positive"),
    ("ppo.obs_clip", lambda c: c.ppo.obs_clip > 0, "must be positive"),
    ("ppo.reward_scale", lambda c: c.ppo.reward_scale > 0, "must be positive"),
    ("ppo.demos", lambda c: c.ppo.demos in DEMONSTRATIONS, f"must be one of {', '.join(DEMONSTRATIONS)}"),
    ("ppo.demo_seeds", lambda c: c.ppo.demo_seeds > 0, "must be positive"),
    ("ppo.bc_weight", lambda c: c.ppo.bc_weight >= 0, "must be 0 or positive"),
    ("ppo.bc_decay", lambda c: 0 <= c.ppo.bc_decay <= 1, "must be in [0, 1]"),
    ("ppo.bc_pretrain", lambda c: c.ppo.bc_pretrain >= 0, "must be 0 or positive"),
    ("ppo.demo_dagger", lambda c: c.ppo.demo_dagger >= 0, "must be 0 or positive"),
    ("ppo.critic_warmup", lambda c: c.ppo.critic_warmup >= 0, "must be 0 or positive"),
    ("ppo.update_norm", lambda c: isinstance(c.ppo.update_norm, bool), "must be true or false"),
)

# a PPO run's iterations: with demonstrations, 0 is the warm start alone (saved as the run's iteration-0 checkpoint)
PPO_ITERATIONS_CHECK = (
    "iterations", lambda c: c.iterations > 0 or (c.iterations == 0 and c.ppo.demos != "none" and c.ppo.bc_pretrain > 0),
    "must be positive (0, the warm start alone, needs ppo.demos and ppo.bc_pretrain epochs)")


def with_ppo_iterations(checks: tuple) -> tuple:
    """``checks`` with :data:`PPO_ITERATIONS_CHECK` in place of their plain iterations check."""
    return tuple(PPO_ITERATIONS_CHECK if c[0] == "iterations" else c for c in checks)


# the same for D-Grasp's PPO run (the env's: its config's validate)
_CHECKS = (
    *with_ppo_iterations(_RUN_CHECKS),
    ("backend", lambda c: c.backend in ("local", "ray"), "must be local or ray"),
    *PPO_CHECKS,
    ("ppo.demos", lambda c: c.ppo.demos == "none" or (isinstance(c.env, DGraspTask) and not c.env.gym_id
                                                       and c.env.base_controller == "none"),
     "scripted needs a D-Grasp env of its own actions (env.gym_id empty, env.base_controller none)"),
)



@dataclass(frozen=True)
class TD3Config:
    """TD3 hyper-parameters (Fujimoto et al. 2018's, the noise scaled to small residual actions), and
    TD3+BC's actor loss (Fujimoto & Gu 2021) with ``bc_weight`` > 0."""

    hidden: tuple[int, ...] = (256, 256)   # MLP of the actor and of each of the twin critics, ReLU
    actor_lr: float = 3e-4                 # Adam learning rate of the actor (> 0)
    critic_lr: float = 3e-4                # Adam learning rate of the critics (> 0)
    gamma: float = 0.99                    # discount, in (0, 1]
    tau: float = 0.005                     # soft target update per actor step, in (0, 1]
    policy_delay: int = 2                  # critic updates per actor update and target update
    noise: str = "gaussian"                # exploration noise on the actor's action: 'gaussian' (white) or 'ou'
                                           # (Ornstein-Uhlenbeck: time-correlated, restarting at 0 each episode)
    noise_std: float = 0.03                # its std in action units (OU: the stationary std)
    ou_theta: float = 0.15                 # OU mean reversion per step, in (0, 1]: correlated over ~1/theta steps
    target_noise: float = 0.02             # TD3's target-policy smoothing noise std, action units
    target_noise_clip: float = 0.05        # its clip, action units
    batch_size: int = 256                  # transitions per update
    buffer_size: int = 100_000             # replay capacity in transitions, allocated on the first frames and dumped
                                           # whole beside each checkpoint (D-Grasp: ~2.5 kB a transition, 250 MB)
    learning_starts: int = 2_000           # frames in the buffer before the first update (at least batch_size)
    updates_per_frame: float = 0.25        # updates per collected frame (update-to-data ratio)
    reward_scale: float = 1.0              # rewards are multiplied by this for learning (logs stay unscaled)
    obs_clip: float = 10.0                 # observations are normalized by running stats, then clipped
    bc_weight: float = 0.0                 # alpha: 0 plain TD3; > 0 TD3+BC, actor loss -alpha Q / mean|Q| + mean((a / noise_std)^2):
                                           # a pull towards zero action, the base controller's (none: towards 0)


@dataclass
class TD3RunConfig(DGraspRun):
    """One TD3 run of a D-Grasp task. An iteration collects ``steps_per_env`` frames per env into
    the replay buffer, then updates."""

    iterations: int = 100             # train until this many iterations (on --resume: the new total)
    td3: TD3Config = field(default_factory=TD3Config)

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """ValueError naming every run and TD3 field outside its domain as ``spell(dotted name)``,
        then the env's checks (as ``TrainConfig.validate``)."""
        validate_run(self, _TD3_CHECKS, spell)


_TD3_CHECKS = (
    *_RUN_CHECKS,
    ("td3.hidden", lambda c: len(c.td3.hidden) > 0 and min(c.td3.hidden) > 0, "needs one or more positive layer sizes"),
    ("td3.actor_lr", lambda c: c.td3.actor_lr > 0, "must be positive"),
    ("td3.critic_lr", lambda c: c.td3.critic_lr > 0, "must be positive"),
    ("td3.gamma", lambda c: 0 < c.td3.gamma <= 1, "must be in (0, 1]"),
    ("td3.tau", lambda c: 0 < c.td3.tau <= 1, "must be in (0, 1]"),
    ("td3.policy_delay", lambda c: c.td3.policy_delay > 0, "must be positive"),
    ("td3.noise", lambda c: c.td3.noise in ("gaussian", "ou"), "must be gaussian or ou"),
    ("td3.noise_std", lambda c: c.td3.noise_std >= 0, "must be 0 or positive"),
    ("td3.ou_theta", lambda c: 0 < c.td3.ou_theta <= 1, "must be in (0, 1]"),
    ("td3.target_noise", lambda c: c.td3.target_noise >= 0, "must be 0 or positive"),
    ("td3.target_noise_clip", lambda c: c.td3.target_noise_clip >= 0, "must be 0 or positive"),
    ("td3.batch_size", lambda c: c.td3.batch_size > 0, "must be positive"),
    ("td3.buffer_size", lambda c: c.td3.buffer_size >= c.td3.batch_size, "must be at least td3.batch_size"),
    ("td3.learning_starts", lambda c: c.td3.batch_size <= c.td3.learning_starts <= c.td3.buffer_size,
     "must be at least td3.batch_size and at most td3.buffer_size"),
    ("td3.updates_per_frame", lambda c: c.td3.updates_per_frame >= 0, "must be 0 or positive"),
    ("td3.reward_scale", lambda c: c.td3.reward_scale > 0, "must be positive"),
    ("td3.obs_clip", lambda c: c.td3.obs_clip > 0, "must be positive"),
    ("td3.bc_weight", lambda c: c.td3.bc_weight >= 0, "must be 0 (plain TD3) or positive"),
)

def get(cfg: Any, name: str) -> Any:
    """The value of a dotted field name (``"ppo.gamma"``)."""
    for part in name.split("."):
        cfg = getattr(cfg, part)
    return cfg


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
# fields added later, with the value that runs saved before them had (not today's default); every
# other field an older run lacks had today's default then
_ADDED = {DGraspTask: {"start_pose": "open"}}


def from_dict(cls: type, values: dict) -> Any:
    """Inverse of ``to_dict``, also for the configs of older runs (``_REMOVED``, ``_ADDED``; the env
    fields of the EnvConfig they were saved from are DGraspTask's); unknown keys raise ValueError
    naming them."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    values = {**_ADDED.get(cls, {}), **{k: v for k, v in values.items() if k not in _REMOVED}}
    unknown = set(values) - names
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown config keys {sorted(unknown)}")
    kwargs = {}
    for name, value in values.items():
        if dataclasses.is_dataclass(hints[name]):
            kwargs[name] = from_dict(hints[name], value)
        elif isinstance(value, list):
            kwargs[name] = tuple(value)
        else:
            kwargs[name] = value
    return cls(**kwargs)


def residual_env(env: DGraspTask) -> DGraspTask:
    """The env of the residual recipes (not the thesis'): actions are residuals on the scripted
    approach+close controller, on the success protocol's episode (60 grasp steps, the table drops,
    the 5 s hold), so the return sees whether the grasp holds (mustard bottle, scripted: held ->
    return 151, dropped -> -3311; on the grasp env 130 vs 67)."""
    return dataclasses.replace(env, base_controller="approach_close", episode="motion", goal_range="hold")


def _residual(cfg: TrainConfig) -> TrainConfig:
    """PPO on ``residual_env``, one whole episode per env and batch. The std starts at 0.03, not
    1.0: white noise on the finger actions shakes the scripted grasps loose (held 0.60 of 20
    mustard references without noise, 0.55 / 0.05 / 0.00 at std 0.03 / 0.1 / 0.3)."""
    env = residual_env(cfg.env)
    ppo = dataclasses.replace(cfg.ppo, init_std=0.03, min_std=0.01)
    return dataclasses.replace(cfg, env=env, ppo=ppo, steps_per_env=env.motion_steps())

# `hoi train dgrasp --preset NAME`: a new run's defaults, before the flags given
PRESETS: dict[str, Callable[[TrainConfig], TrainConfig]] = {
    # the thesis' recipe: SPEC PPO on stratified batches (every label in the same number of envs);
    # per object with --env.objects, every label x k envs with --envs-per-worker
    "reference": lambda cfg: dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, stratified=True)),
    "residual": _residual,
}



def _td3_residual(cfg: TD3RunConfig) -> TD3RunConfig:
    """TD3 on ``residual_env``: one whole episode per env and iteration, the exploration noise
    TD3Config's small default (0.03)."""
    env = residual_env(cfg.env)
    return dataclasses.replace(cfg, env=env, steps_per_env=env.motion_steps())

# `hoi train dgrasp --algo td3 --preset NAME`
TD3_PRESETS: dict[str, Callable[[TD3RunConfig], TD3RunConfig]] = {"residual": _td3_residual}
