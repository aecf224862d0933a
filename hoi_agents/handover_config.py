"""Typed configuration of the handover agent's training (SPEC §3 "Agent"): the task's env, the TD3 + BC
hyper-parameters, stage 1's and stage 2's episode recipes, the network sizes and the run
(``TD3BCConfig``, ``hoi train handover --algo td3bc``); the offline behaviour-cloning warm start
(``BCConfig``, ``hoi train handover --algo bc``); the grasp predictor's data and training
(``GraspPredictorConfig``, ``hoi train handover --algo grasp-predictor``).

Defaults are SPEC's values where SPEC gives one (γ 0.95, τ 1e-4, lr 3e-4 / encoders 1e-3, policy
delay 2, explore ratio 0.5, 70% random starts 0.2–0.5 m from the object, 3–15 expert steps, DAgger
5 < step < 12 with p 0.5, DART ±0.04 m / ±0.2 rad); the rest (batch, buffer, noise, episode cap,
update ratio) are marked as this project's. The networks default to ``CPU_SIZES`` (what this
machine trains in hours); the preset ``spec`` (``hoi train handover --preset spec``) gives SPEC's
sizes, ``small`` a recipe that learns one easy scene in minutes (``small_recipe``). Every field is a flag of ``hoi train handover`` (``--td3.tau 5e-3 --stage1.dagger-p 0 ...``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable, ClassVar

from hoi_agents.config import get
from hoi_agents.handover_sizes import CPU_SIZES, SMALL_SIZES, NetSizes
from hoi_gym import checks
from hoi_gym.envs.handover import CAMERA_SIZE, MAX_GRASP_STANDOFF
from hoi_gym.tasks.handover import GRASP_STANDOFF
from hoi_gym.human.sets import SPLIT_KINDS, SUBSETS, load_handover_set


@dataclass(frozen=True)
class HandoverTask:
    """The env of a handover run: ``HOI/Handover-v0``'s scenes and wrist camera, sequential (stage 1:
    the human static at its final frame; stage 2's trainer makes it simultaneous); its other options
    keep their defaults."""

    GYM_ID: ClassVar[str] = "HOI/Handover-v0"

    collection: str = "ycb"          # the bundled handover set
    split: str = "s0"                # scene split: s0 (seen), s1 subjects, s2 handedness, s3 objects
    subset: str = "train"            # train, val, test or all of the split
    scenes: tuple[int, ...] = ()     # only these scenes (indices into the subset; empty: all of it)
    camera_size: int = CAMERA_SIZE   # wrist-camera pixels per side
    grasp_standoff: float = GRASP_STANDOFF  # the grasp phase's forward distance [m] (SPEC 0.08; 0: the "w/o
                                     # standoff" ablation, the policy approaching the grasp itself)

    def env_id(self) -> str:
        return self.GYM_ID

    def env_kwargs(self) -> dict:
        """HandoverEnv's kwargs (the scenes loaded when ``scenes`` picks some: ValueError for an index
        outside the subset)."""
        kwargs = {"setting": "sequential", "camera_size": self.camera_size, "grasp_standoff": self.grasp_standoff}
        if not self.scenes:
            return {**kwargs, "collection": self.collection, "split": self.split, "subset": self.subset}
        every = load_handover_set(self.collection, self.split, self.subset)
        return {**kwargs, "scenes": [every[checks.check_index("env.scenes", i, len(every))] for i in self.scenes]}

    def scene_count(self) -> int:
        """How many scenes the env holds (ValueError as :meth:`env_kwargs`)."""
        kwargs = self.env_kwargs()
        return len(kwargs["scenes"]) if "scenes" in kwargs else len(load_handover_set(self.collection, self.split,
                                                                                        self.subset))

    def validate(self, spell: Callable[[str], str] = str) -> None:
        checks.check_choice(spell("split"), self.split, SPLIT_KINDS)
        checks.check_choice(spell("subset"), self.subset, (*SUBSETS, "all"))
        if not all(isinstance(i, int) and i >= 0 for i in self.scenes):
            raise ValueError(f"{spell('scenes')} must be scene indices (integers >= 0), got {self.scenes!r}")
        checks.check_int(spell("camera_size"), self.camera_size, 1)
        checks.check_in_range(spell("grasp_standoff"), self.grasp_standoff, 0.0, MAX_GRASP_STANDOFF)


@dataclass(frozen=True)
class TD3Params:
    """TD3 + BC (SPEC §3 "Agent" unless marked)."""

    gamma: float = 0.95              # discount
    tau: float = 1e-4                # target-network soft-update rate per actor step: slow tracking (the
                                     # targets follow over ~1 / tau = 10,000 actor steps)
    lr: float = 3e-4                 # Adam learning rate of the MLPs and heads
    encoder_lr: float = 1e-3         # Adam learning rate of the PointNet++ encoders
    policy_delay: int = 2            # critic steps per actor step and target update
    bc_weight: float = 0.9           # lambda: actor loss lambda L_BC + (1 - lambda) L_DDPG in stage 1 (SPEC: the
                                     # RL term 0.1; stage 2's: stage2.bc_weight); 1: behaviour cloning alone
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
    expert_hand_aware: bool = True   # the expert plans around the human hand (false: its "no hand awareness"
                                     # variant, the GA-DDPG-like baseline's teacher, with --net.hand-points false)


@dataclass(frozen=True)
class Stage2Params:
    """Stage 2's episodes (SPEC §3: simultaneous, the teacher a frozen copy of the stage-1 policy, no
    DAgger, no expert-started episodes, every episode from home)."""

    explore_ratio: float = 0.5       # share of the student's episodes (RL, unlabelled); the others the teacher's,
                                     # labelled with its actions (not SPEC: GA-DDPG's ratio, as stage 1)
    bc_weight: float = 0.8           # lambda of stage 2's actor loss (SPEC: the RL term 0.2)
    grasp: str = "expert"            # the grasp decision of both: expert, or a grasp-predictor run (or its checkpoint)
    max_steps: int = 50              # steps before an episode is cut (truncated; not SPEC: the human moves for
                                     # 2-4 s, 13-27 steps, then the approach takes 5-15)


@dataclass
class TD3BCConfig:
    """One TD3 + BC run of the handover agent, stage 1 or 2: env, TD3 + BC, the stage's episodes,
    network sizes, length, seed. Stage 2 starts from the stage-1 run ``init`` (its actor and critics;
    the teacher a frozen copy of its actor) with its own replay buffer."""

    env: HandoverTask = field(default_factory=HandoverTask)  # the task's env config (hoi_agents.registry)
    td3: TD3Params = field(default_factory=TD3Params)
    stage: int = 1                   # 1: sequential, the expert as teacher; 2: simultaneous, stage 1's actor as teacher
    init: str = ""                   # the run folder (or its checkpoint.pt) it starts from: stage 2 a stage-1 run
                                     # or a warm start (--algo bc), stage 1 a warm start (empty: from scratch)
    stage1: Stage1Params = field(default_factory=Stage1Params)
    stage2: Stage2Params = field(default_factory=Stage2Params)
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

    @property
    def bc_weight(self) -> float:
        """The stage's lambda: ``td3.bc_weight`` in stage 1, ``stage2.bc_weight`` in stage 2."""
        return self.td3.bc_weight if self.stage == 1 else self.stage2.bc_weight

    @property
    def max_steps(self) -> int:
        """The stage's episode cap."""
        return self.stage1.max_steps if self.stage == 1 else self.stage2.max_steps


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
    ("stage1.expert_hand_aware", lambda c: isinstance(c.stage1.expert_hand_aware, bool), "must be true or false"),
    ("stage", lambda c: c.stage in (1, 2), "must be 1 or 2"),
    ("init", lambda c: bool(c.init) or c.stage == 1, "must name the run stage 2 starts from"),
    ("stage2.explore_ratio", lambda c: _share(c.stage2.explore_ratio), "must be in [0, 1]"),
    ("stage2.bc_weight", lambda c: _share(c.stage2.bc_weight), "must be in [0, 1]"),
    ("stage2.grasp", lambda c: bool(c.stage2.grasp), "must be expert or a grasp-predictor checkpoint"),
    ("stage2.max_steps", lambda c: c.stage2.max_steps > 0, "must be positive"),
)

def small_recipe(cfg: TD3BCConfig) -> TD3BCConfig:
    """``--preset small``: a stage-1 recipe that learns an easy scene in minutes, not SPEC's (a handover on
    s0 test scene 2 after 30-40 episodes, tests/test_handover_learning.py): ``SMALL_SIZES``, lr 3e-3
    (encoders too), an actor step per critic step, home starts only, and λ = 1 (with SPEC's 0.9 the
    untrained critic's term kept the actor from the standoff in 50 episodes), DAgger on every actor
    step (the actor drifted off near the standoff, where the expert's episodes give few labels)."""
    return dataclasses.replace(
        cfg, net=SMALL_SIZES, td3=dataclasses.replace(cfg.td3, lr=3e-3, encoder_lr=3e-3, policy_delay=1, bc_weight=1.0),
        stage1=dataclasses.replace(cfg.stage1, random_start=0.0, dagger_before=cfg.stage1.max_steps, dagger_p=1.0))


# `hoi train handover --preset NAME`: a new run's defaults, before the flags given
PRESETS: dict[str, Callable[[TD3BCConfig], TD3BCConfig]] = {
    "cpu": lambda cfg: cfg,  # the defaults: CPU_SIZES (hoi_agents.handover_models says what is shrunk)
    "spec": lambda cfg: dataclasses.replace(cfg, net=NetSizes()),  # SPEC §3's network sizes and 1,024 points
    "small": small_recipe,
}


@dataclass(frozen=True)
class BCDataParams:
    """The warm start's dataset (``hoi_agents.handover_bc_data``): stage 1's expert episodes, then the
    DAgger rounds' episodes of the actor relabelled by the expert, in chunk files of its run's ``data/``."""

    episodes: int = 1000             # expert episodes (on --resume: a larger number collects only the new ones)
    chunk_episodes: int = 20         # episodes per chunk file (the unit a rerun keeps or collects)
    val_chunks: int = 1              # the first chunks held out for the validation losses (0: none)
    workers: int = 1                 # collection processes (collection only: each with its own env)
    dagger_every: int = 0            # epochs between DAgger rounds (0: none): the actor drives, the expert labels
                                     # every step it takes, the episodes join the dataset
    dagger_episodes: int = 100       # episodes per DAgger round


@dataclass
class BCConfig:
    """The handover agent's offline behaviour-cloning warm start (``hoi_agents.handover_bc``, ``hoi train
    handover --algo bc``; not SPEC, whose stage 1 learns online from the start): the dataset, then
    ``iterations`` epochs of the stage-1 actor's imitation terms, ``L_BC + aux_weight L_AUX``. Its
    checkpoint starts a TD3 + BC run (``--init RUN``, stage 1 or 2) and evaluates as one."""

    env: HandoverTask = field(default_factory=HandoverTask)  # the scenes (hoi_agents.registry)
    stage1: Stage1Params = field(default_factory=Stage1Params)  # the episodes' starts, DART and cap; the expert
                                     # episodes' explore ratio is 0 and a DAgger round's 1, relabelled on every
                                     # actor step, so explore_ratio and dagger_* must keep their defaults
    data: BCDataParams = field(default_factory=BCDataParams)
    net: NetSizes = field(default_factory=lambda: CPU_SIZES)  # the actor's sizes (a TD3 + BC run from it: the same)
    proprio: bool = False            # arm joints, gripper width and end-effector pose join the embedding
    lr: float = 1e-3                 # Adam learning rate of the MLP and heads (not SPEC: the small case's order)
    encoder_lr: float = 1e-3         # ... and of the PointNet++ encoder
    aux_weight: float = 1.0          # weight of the auxiliary grasp-goal loss (0: off)
    batch_size: int = 256            # labelled frames per step (not SPEC: sized for this CPU)
    iterations: int = 20             # epochs over the labelled frames (on --resume: the new total)
    seed: int = 0                    # seeds the episodes, the initialization and each epoch's order
    torch_threads: int = 1           # learner threads
    checkpoint_every: int = 1        # epochs between checkpoints

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """ValueError naming every field outside its domain as ``spell(dotted name)``, then the env's
        and the sizes' checks."""
        bad = [f"{spell(name)} {message}, got {get(self, name)!r}" for name, ok, message in _BC_CHECKS if not ok(self)]
        fixed = Stage1Params()
        bad += [f"{spell(f'stage1.{name}')} is set by the warm start (expert episodes, then DAgger rounds), got "
                f"{getattr(self.stage1, name)!r}" for name in BC_FIXED_STAGE1
                if getattr(self.stage1, name) != getattr(fixed, name)]
        if bad:
            raise ValueError("; ".join(bad))
        self.env.validate(lambda name: spell(f"env.{name}"))
        self.net.validate(lambda name: spell(f"net.{name}"))
        TD3BCConfig(stage1=self.stage1).validate(spell)  # stage 1's checks of the episode recipe


BC_FIXED_STAGE1 = ("explore_ratio", "dagger_after", "dagger_before", "dagger_p")  # set per episode kind
_BC_CHECKS = (
    ("data.episodes", lambda c: c.data.episodes > 0, "must be positive"),
    ("data.chunk_episodes", lambda c: c.data.chunk_episodes > 0, "must be positive"),
    ("data.val_chunks", lambda c: 0 <= c.data.val_chunks < math.ceil(c.data.episodes / c.data.chunk_episodes),
     "must be 0 or more and leave a training chunk"),
    ("data.workers", lambda c: c.data.workers > 0, "must be positive"),
    ("data.dagger_every", lambda c: c.data.dagger_every >= 0, "must be 0 or positive"),
    ("data.dagger_episodes", lambda c: c.data.dagger_episodes > 0, "must be positive"),
    ("lr", lambda c: c.lr > 0, "must be positive"),
    ("encoder_lr", lambda c: c.encoder_lr > 0, "must be positive"),
    ("aux_weight", lambda c: c.aux_weight >= 0, "must be 0 or positive"),
    ("batch_size", lambda c: c.batch_size > 0, "must be positive"),
    ("iterations", lambda c: c.iterations > 0, "must be positive"),
    ("torch_threads", lambda c: c.torch_threads > 0, "must be positive"),
    ("checkpoint_every", lambda c: c.checkpoint_every > 0, "must be positive"),
)


@dataclass(frozen=True)
class GraspDataParams:
    """The grasp predictor's data (SPEC §3: pre-grasp poses with noise, labelled by executing the
    forward grasp in simulation): per scene, the expert plans its grasp from home with the human
    static at its final frame; each pose is its standoff with noise, the arm put there by IK; its label,
    whether the grasp phase run from there ends in success. Lengths in m, angles in rad."""

    poses_per_scene: int = 40        # noisy standoff poses drawn per scene (unreachable ones are dropped)
    pos_noise: float = 0.005         # Gaussian std of the position offset per axis (not SPEC: at the expert's own
                                     # tolerances, 0.01 m / 0.1 rad, a sixth of the labels were positive; here a third)
    rot_noise: float = 0.05          # Gaussian std of the rotation vector per axis, end-effector frame (not SPEC)
    noise_scales: tuple[float, ...] = (1.0, 4.0)  # each pose's noise is scaled by one of these, drawn uniformly:
                                     # near the standoff and farther (the predictor is asked on the whole approach)
    max_time: float = 5.0            # each label's episode timeout [s] (not SPEC's 13: a grasp phase from t = 0
                                     # ends within 2 s when it succeeds; a missed one would run to the timeout)
    actor: str = ""                  # a handover actor (checkpoint or policy file) whose own approaches are labelled
                                     # too ("": none; not SPEC: DAgger for the predictor, hoi_agents.grasp_data)
    actor_episodes: int = 1          # its episodes per scene: the first from home, the others from random starts
    actor_every: int = 3             # label the arm's pose every this many of its steps
    workers: int = 1                 # labelling processes, each with its own envs (the chunks do not depend on it)


@dataclass
class GraspPredictorConfig:
    """The grasp predictor's run (``hoi_agents.grasp_training``): its data on the env's scenes, its own
    PointNet++ (``net``'s encoder sizes) and MLP, BCE training, the firing threshold."""

    env: HandoverTask = field(default_factory=HandoverTask)  # the scenes labelled (hoi_agents.registry)
    data: GraspDataParams = field(default_factory=GraspDataParams)
    net: NetSizes = field(default_factory=lambda: CPU_SIZES)  # its encoder's sizes and points (the *_hidden unused)
    hidden: int = 128                # the MLP's 2 hidden layers on the embedding
    xyz_scale: float = 10.0          # the encoder's xyz (and radii) times this: decimetres (not SPEC: in metres the
                                     # net did not fit 285 training samples in 60 epochs; here train AUC 0.95 in 40)
    threshold: float = 0.9           # the grasp phase starts when the probability exceeds it (SPEC 0.9)
    val_share: float = 0.25          # share of the scenes held out for validation (none with one scene)
    lr: float = 3e-4                 # Adam learning rate (not SPEC; 1e-3 stalled at the constant predictor on one
                                     # seed, 40 epochs at AUC <= 0.67; 3e-4: val AUC 0.85 after one, same data)
    batch_size: int = 32             # samples per step (not SPEC)
    iterations: int = 30             # training epochs (on --resume: the new total)
    seed: int = 0                    # seeds the poses, the split, the initialization and each epoch's order
    torch_threads: int = 1
    checkpoint_every: int = 5        # epochs between checkpoints

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """ValueError naming every field outside its domain as ``spell(dotted name)``, then the env's
        and the sizes' checks."""
        bad = [f"{spell(name)} {message}, got {get(self, name)!r}" for name, ok, message in _PREDICTOR_CHECKS
               if not ok(self)]
        if bad:
            raise ValueError("; ".join(bad))
        self.env.validate(lambda name: spell(f"env.{name}"))
        self.net.validate(lambda name: spell(f"net.{name}"))


_PREDICTOR_CHECKS = (
    ("data.poses_per_scene", lambda c: c.data.poses_per_scene > 0, "must be positive"),
    ("data.pos_noise", lambda c: c.data.pos_noise >= 0, "must be 0 or positive"),
    ("data.rot_noise", lambda c: c.data.rot_noise >= 0, "must be 0 or positive"),
    ("data.noise_scales", lambda c: len(c.data.noise_scales) > 0 and all(s >= 0 for s in c.data.noise_scales),
     "needs one or more scales >= 0"),
    ("data.max_time", lambda c: c.data.max_time > 0, "must be positive"),
    ("data.actor_episodes", lambda c: c.data.actor_episodes > 0, "must be positive"),
    ("data.actor_every", lambda c: c.data.actor_every > 0, "must be positive"),
    ("data.workers", lambda c: c.data.workers > 0, "must be positive"),
    ("hidden", lambda c: c.hidden > 0, "must be positive"),
    ("xyz_scale", lambda c: c.xyz_scale > 0, "must be positive"),
    ("threshold", lambda c: _share(c.threshold), "must be in [0, 1]"),
    ("val_share", lambda c: 0 <= c.val_share < 1, "must be in [0, 1)"),
    ("lr", lambda c: c.lr > 0, "must be positive"),
    ("batch_size", lambda c: c.batch_size > 0, "must be positive"),
    ("iterations", lambda c: c.iterations > 0, "must be positive"),
    ("torch_threads", lambda c: c.torch_threads > 0, "must be positive"),
    ("checkpoint_every", lambda c: c.checkpoint_every > 0, "must be positive"),
)
