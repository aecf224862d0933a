"""Typed configuration of ArtiGrasp's training (SPEC §2, ``hoi train artigrasp``): the task's env
(``ArtiGraspTask``: the envs' own ``ArtiGraspConfig`` and stage 3's roles) and the run
(``ArtiGraspRun``: the curriculum stage, stage 3's start from stages 1–2, the critic, PPO).

PPO's settings are ``PPOConfig``'s, the D-Grasp reference's (SPEC gives ArtiGrasp no PPO settings
of its own; the thesis trains it with the same PPO). Every field is a flag (``hoi train artigrasp
--stage 3 --init-right runs/s1 --init-left runs/s2 --critic central --env.objects arctic/phone
--ppo.lr 3e-4 ...``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable

from hoi_agents.config import EVAL_CHECKS, LAYOUT_CHECKS, PPO_CHECKS, PPOConfig, RunLayout, validate_run, with_ppo_iterations
from hoi_gym import checks
from hoi_gym.artigrasp_controllers import ACTION_BOUND, ADAPTED_LEADS, UNIT_SCALE
from hoi_gym.envs.artigrasp_config import ArtiGraspConfig
from hoi_gym.tasks import artigrasp as task

HAND_ENV = "HOI/ArtiGraspHand-v0"  # stages 1–2
STAGE_HANDS = {1: "right_hand", 2: "left_hand"}  # the agent each one-hand stage trains (stage 3: both)
STAGE3_FIELDS = ("left_role", "right_role", "fixed_base")  # the env fields of stage 3 only
HAND_FIELDS = ("articulation_prob",)  # ... and of stages 1–2 only
# what a trained hand depends on (what its actions do, the physics): its evaluation keeps them; the
# rest (objects, angles, reward, noise, length, the held hands' gain) is the evaluation's own
POLICY_FIELDS = ("wrist_guidance", "articulation_info", "action_bound", "action_scale", "timestep", "frame_skip")
_ROLES = tuple(role.value for role in task.Role)


@dataclass(frozen=True)
class ArtiGraspTask(ArtiGraspConfig):
    """The env of an ArtiGrasp run: every option of the envs' ArtiGraspConfig (its defaults and
    checks), plus stage 3's roles and base, which are ``artigrasp_v0.parallel_env``'s arguments
    rather than options of both envs."""

    left_role: str = "grasp"         # stage 3: the left hand's role (grasp, articulate, hold_static, motion)
    right_role: str = "articulate"   # stage 3: the right hand's (the reference's stage 3: right turns the top,
                                     # left grasps the base)
    fixed_base: bool = False         # stage 3: weld the object's base to the table (stages 1–2 always do)

    def env_options(self) -> dict:
        """The ArtiGraspConfig fields as the envs' kwargs."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(ArtiGraspConfig)}

    def policy_kwargs(self) -> dict:
        """The env kwargs (:data:`POLICY_FIELDS`) a policy trained on this env must be evaluated with."""
        return {name: getattr(self, name) for name in POLICY_FIELDS}

    def hand_env(self, stage: int) -> HandStageEnv:
        """The one-hand env of curriculum stage ``stage`` (1 or 2), as ``hoi_agents.envs.make_env`` takes it."""
        return HandStageEnv(self, stage)

    def parallel_env(self):
        """Stage 3's env: ``artigrasp_v0.parallel_env`` with these options, roles and base."""
        from hoi_gym.envs import artigrasp_v0

        options = {k: v for k, v in self.env_options().items() if k not in HAND_FIELDS}
        return artigrasp_v0.parallel_env(**options, roles={"left_hand": self.left_role, "right_hand": self.right_role},
                                         fixed_base=self.fixed_base)

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """ArtiGraspConfig's checks, its message's field spelled by ``spell``, then the roles' and the base's."""
        try:
            super().validate()
        except (ValueError, TypeError) as exc:  # the envs' config names the field first; re-spelled for the CLI
            name, _, rest = str(exc).partition(" ")
            raise type(exc)(f"{spell(name)} {rest}") from None
        for name in ("left_role", "right_role"):
            checks.check_choice(spell(name), getattr(self, name), _ROLES)
        checks.check_bool(spell("fixed_base"), self.fixed_base)


@dataclass(frozen=True)
class HandStageEnv:
    """``HOI/ArtiGraspHand-v0`` of curriculum stage ``stage`` (1: right hand, 2: left) on ``task``'s
    options: ``env_id()`` / ``env_kwargs()`` as ``hoi_agents.envs.make_env`` reads them."""

    task: ArtiGraspTask
    stage: int

    def env_id(self) -> str:
        return HAND_ENV

    def env_kwargs(self, index: int | None = None) -> dict:
        """gym.make's kwargs (every env of a run alike; ``index`` unused); the TimeLimit at ``episode_steps``."""
        limit = {"max_episode_steps": self.task.episode_steps} if self.task.episode_steps is not None else {}
        return {"stage": self.stage, **self.task.env_options(), **limit}


@dataclass
class ArtiGraspRun(RunLayout):
    """One run of ArtiGrasp's curriculum (SPEC §2): stage 1 the right hand, stage 2 the left, each
    alone on the fixed-base object (``HOI/ArtiGraspHand-v0``, PPO); stage 3 both hands on the
    free-base object (``artigrasp_v0.parallel_env``, multi-agent PPO), each hand's actor started from
    its stage run (``init_right``, ``init_left``), or both from scratch."""

    env: ArtiGraspTask = field(default_factory=ArtiGraspTask)  # the task's env config (hoi_agents.registry)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    stage: int = 1                   # curriculum stage: 1 right hand, 2 left hand (fixed base), 3 both (free base)
    init_right: str = ""             # stage 3: the stage-1 run (folder, saved run's folder, checkpoint.pt) the
                                     # right hand's actor starts from
    init_left: str = ""              # stage 3: the stage-2 run the left hand's actor starts from (neither: from
                                     # scratch, the thesis' w/o-curriculum ablation)
    critic: str = "central"          # stage 3: central (MAPPO: each hand's critic sees both observations, i.e.
                                     # state()) or local (IPPO: its own observation)
    steps_per_env: int = 300         # frames per env per iteration: one whole episode (env.episode_steps)
    eval_every: int = 20             # iterations between success evaluations on a held-out slice, and the last
                                     # (0: none; hoi_agents.artigrasp_success)
    eval_references: int = 8         # the slice: this many test references of the stage's hand, evenly spread
                                     # (stage 3: episodes of the parallel env)
    eval_seeds: int = 1              # episodes per reference of the slice, each from another reset seed

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """ValueError naming every run and PPO field outside its domain as ``spell(dotted name)``, then
        the env's checks, then that no option is set for an env the stage does not train on."""
        validate_run(self, _CHECKS, spell)
        self._check_scripted_env(spell)
        if self.eval_every and self.env.episode_steps is None:
            raise ValueError(f"{spell('eval_every')} needs {spell('env.episode_steps')} (the evaluation's episodes "
                             f"would never end) or 0, got {self.eval_every}")
        default = ArtiGraspTask()
        for name in HAND_FIELDS if self.stage == 3 else STAGE3_FIELDS:
            if getattr(self.env, name) != getattr(default, name):
                raise ValueError(f"{spell('env.' + name)} is not an option of stage {self.stage}'s env "
                                 f"({'artigrasp_v0.parallel_env' if self.stage == 3 else HAND_ENV})")

    def _check_scripted_env(self, spell: Callable[[str], str]) -> None:
        """ValueError with the env settings ``ppo.demos`` 'scripted' needs, the two ways to pass them
        and the run's, when the run's episode length is too short, its wrist guided, or its
        ``action_bound`` × ``action_scale`` below the D-Grasp-adapted controller's leads
        (:data:`~hoi_gym.artigrasp_controllers.ADAPTED_LEADS`): the demonstrations are that
        controller's, in the run's own env settings."""
        if self.ppo.demos == "none":
            return
        from hoi_gym.artigrasp_controllers import TURN_STEPS
        from hoi_gym.artigrasp_evaluation import ARTICULATION_GRASP_STEPS

        # the controller grasps for ARTICULATION_GRASP_STEPS, then ramps the angle over TURN_STEPS
        least = ARTICULATION_GRASP_STEPS + (TURN_STEPS if self.env.articulation_prob > 0 else 0)
        if self.env.episode_steps is None or self.env.episode_steps < least:
            raise ValueError(f"{spell('env.episode_steps')} must be at least {least} with {spell('ppo.demos')} "
                             f"scripted (the controller's "
                             f"{'grasp and turn take' if least > ARTICULATION_GRASP_STEPS else 'grasp takes'} {least} "
                             f"steps; the run's: {self.env.episode_steps})")
        leads = [self.env.action_bound * scale for scale in self.env.action_scale]
        if self.env.wrist_guidance or any(lead < need * (1 - 1e-9) for lead, need in zip(leads, ADAPTED_LEADS)):
            given = (f"{spell('env.wrist_guidance')} {_text(self.env.wrist_guidance)}, {spell('env.action_bound')} "
                     f"{_text(self.env.action_bound)}, {spell('env.action_scale')} {_flags(self.env.action_scale)}")
            raise ValueError(f"{spell('ppo.demos')} scripted records the D-Grasp-adapted controller, which commands "
                             f"PD targets leading the joints by up to {_flags(ADAPTED_LEADS)} ({spell('env.action_bound')} "
                             f"x {spell('env.action_scale')}) and aims the wrist itself: pass "
                             f"{spell('env.wrist_guidance')} false with {spell('env.action_bound')} {_text(ACTION_BOUND)}, "
                             f"or with {spell('env.action_bound')} 1 {spell('env.action_scale')} {_flags(UNIT_SCALE)} "
                             f"(the run's: {given})")


def _text(value) -> str:
    """``value`` as a flag takes it (true / false, numbers as given)."""
    return str(value).lower() if isinstance(value, bool) else str(value)


def _flags(values) -> str:
    """A tuple as a flag takes it: its items, space-separated."""
    return " ".join(f"{v:g}" for v in values)


_CHECKS = (
    ("stage", lambda c: c.stage in (1, 2, 3), "must be 1 (right hand), 2 (left hand) or 3 (both hands)"),
    *with_ppo_iterations(LAYOUT_CHECKS),
    *PPO_CHECKS,
    ("ppo.demos", lambda c: c.ppo.demos == "none" or c.stage in STAGE_HANDS,
     "applies to stages 1-2 (one hand): stage 3's hands start from their warm-started stage runs "
     "(init_right, init_left)"),
    *EVAL_CHECKS,
    ("critic", lambda c: c.critic in ("central", "local"), "must be central or local"),
    ("critic", lambda c: c.stage == 3 or c.critic == "central", "applies to stage 3 only (one hand: its own critic)"),
    ("init_right", lambda c: c.stage == 3 or not c.init_right, "applies to stage 3 only"),
    ("init_left", lambda c: c.stage == 3 or not c.init_left, "applies to stage 3 only"),
    ("init_left", lambda c: bool(c.init_left) == bool(c.init_right),
     "must come with the right hand's run (both: stage 3 from stages 1-2; neither: from scratch)"),
)
