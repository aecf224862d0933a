"""The D-Grasp envs' one typed config, :class:`DGraspConfig`, and their episode constants.

Torch-free and validated once: ``HOI/DGrasp-v0`` and ``HOI/DGraspMotion-v0`` take its fields as kwargs,
their task core (:class:`~hoi_gym.envs.dgrasp_core.DGraspCore`) reads it, and ``hoi_agents`` nests it
in its run config.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from hoi_gym import checks, metrics
from hoi_gym.approach_close import BASE_CONTROLLERS
from hoi_gym.hand import SIDES
from hoi_gym.sim.scene import TIMESTEP
from hoi_gym.sim.objects import OBJECT_INERTIAS
from hoi_gym.tasks import dgrasp as task

FRAME_SKIP = 13  # control every 13 sim steps, about 30 ms (34.6 Hz)
EPISODE_STEPS = 195
GRASP_STEPS = 60  # the motion env's grasping phase: the table drops away at step 61 (SPEC §1)


@dataclass(frozen=True)
class DGraspConfig:
    """Every option of the D-Grasp envs with its SPEC default: the family's one typed config.

    ``HOI/DGrasp-v0`` (:class:`DGraspEnv`) takes the fields but the motion env's (those from
    ``grasp_steps`` on); ``HOI/DGraspMotion-v0`` (:class:`~hoi_gym.envs.dgrasp_motion.DGraspMotionEnv`)
    takes all but ``episode_steps``. Either env takes them as kwargs (``gym.make(id, side="left")``)
    or from a config (``DGraspEnv.from_config(cfg)``) and checks them once, with :meth:`validate`.

    start_pose 'pregrasp' starts at the reference's ``start_qpos`` (D-Grasp's ``qpos_reset``; a
    reference without one gets :func:`hoi_gym.grasps.pregrasp.median_pregrasp`) with the reference's
    reset noise: wrist x, y ±reset_noise_pos, z +reset_lift, ±reset_noise_rot on all 48 angles,
    fingers included; 'open', the earlier start, the open hand start_distance behind the label wrist
    (along object -> wrist), noise on the wrist x, y and Euler angles only. label_start_prob is
    reference state initialization, a training curriculum not in the reference. action_bound: the
    reference does not bound the network output (only the PD targets are clipped to the joint
    limits); the default 1 keeps Gymnasium's normalized convention, which caps a residual at one
    scale unit per step (the wrist at 1 mm from its guidance target, a finger at 0.015 rad past its
    current angle). base_controller (not in the reference, a switchable choice): 'approach_close' adds
    :class:`hoi_gym.approach_close.ApproachClosePolicy`'s action to each action before the bound, so a
    zero-initialised policy starts as the scripted controller and learns a residual on it (motion
    phase included: the controller keeps the fingers closing). episode_steps: ``gym.make("HOI/DGrasp-v0")`` passes None, so that its TimeLimit
    (195, or gym.make's ``max_episode_steps``) ends the episodes.
    """

    side: str = "right"                    # hand: 'right' or 'left'
    collection: str = "ycb"                # bundled reference set the episodes draw from (unless references are given)
    split: str = "train"                   # its split: 'train', 'test' or 'all'
    features: str = "dgrasp"               # observation: 'dgrasp' (Φ, 279) or 'raw' (the state, 138: w/o feature layer)
    goal_space: bool = True                # goal blocks of Φ (false: zeroed, the w/o goal-space ablation)
    contact_reward: bool = True            # contact reward r_c and the impulse term (false: dropped, the ablation)
    wrist_guidance: bool = True            # wrist PD target biased toward the label (false: the ablation)
    reward_weights: task.RewardWeights = task.RewardWeights()  # weights of the reward terms
    start_pose: str = "pregrasp"           # episode start: the reference's pre-grasp ('pregrasp') or the open hand ('open')
    start_distance: float = 0.1            # 'open' start: the hand this far behind the label wrist [m]
    reset_noise_pos: float = 0.02          # reset noise on the wrist x, y: uniform in ± this [m]
    reset_noise_rot: float = 0.05          # reset noise on the angles (pregrasp: all 48; open: the wrist's): ± this [rad]
    reset_lift: float = task.RESET_LIFT    # 'pregrasp' start: the wrist this much higher [m]
    label_start_prob: float = 0.0          # curriculum: fraction of episodes starting at the label, no noise (0: reference)
    action_bound: float = 1.0              # action space [-b, b]^51; the reference leaves the network output unbounded
    base_controller: str = "none"          # 'approach_close': actions are residuals on the scripted approach+close
                                           # controller's (zero action = the controller); 'none': the reference's
    object_inertia: str = "real"           # object inertia: the mesh's ('real') or the reference's identity ('unit')
    frame_skip: int = FRAME_SKIP           # simulation steps per control step (13: about 30 ms)
    episode_steps: int | None = EPISODE_STEPS  # grasp env: truncate after this many steps (none: no limit of its own)
    width: int = 480                       # rgb_array frame width [px]
    height: int = 360                      # rgb_array frame height [px]
    grasp_steps: int = GRASP_STEPS         # motion env: control steps of the grasping phase before the table drops
    window_s: float = metrics.WINDOW_S     # motion env: the object must be held this long after the table drops [s]
    goal_range: str = "easy"               # motion env: the SPEC's random goal set, 'easy' or 'hard'; 'hold': the
                                           # object's start pose (the success protocol's episode)
    flat: bool = False                     # motion env: Flat-RL, the policy drives the wrist throughout (no motion module)
    static_grasp: bool = False             # motion env: fingers frozen at the phase switch
    motion_wrist_kp: float = task.MOTION_WRIST_KP  # motion env: wrist translation gain during motion synthesis

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """Raise ValueError / TypeError naming the first field outside its domain as ``spell(field)``
        (default: the field's name; the ``hoi`` CLI passes its flag). collection and split are
        checked where the references are loaded (not at all when the env is given references)."""
        checks.check_choice(spell("side"), self.side, SIDES)
        checks.check_choice(spell("features"), self.features, ("dgrasp", "raw"))
        for name in ("goal_space", "contact_reward", "wrist_guidance", "flat", "static_grasp"):
            checks.check_bool(spell(name), getattr(self, name))
        if not isinstance(self.reward_weights, task.RewardWeights):
            raise TypeError(f"{spell('reward_weights')} must be a hoi_gym.tasks.dgrasp.RewardWeights, e.g. "
                            f"RewardWeights(position=2.0), got {type(self.reward_weights).__name__}")
        for name, weight in vars(self.reward_weights).items():  # the terms carry their signs (penalties <= 0)
            checks.check_non_negative(spell(f"reward_weights.{name}"), weight)
        checks.check_choice(spell("start_pose"), self.start_pose, task.START_POSES)
        for name in ("start_distance", "reset_noise_pos", "reset_noise_rot", "reset_lift"):
            checks.check_non_negative(spell(name), getattr(self, name))
        checks.check_in_range(spell("label_start_prob"), self.label_start_prob, 0.0, 1.0)
        checks.check_positive(spell("action_bound"), self.action_bound)
        checks.check_choice(spell("base_controller"), self.base_controller, ("none", *BASE_CONTROLLERS))
        checks.check_choice(spell("object_inertia"), self.object_inertia, OBJECT_INERTIAS)
        for name in ("frame_skip", "width", "height"):
            checks.check_int(spell(name), getattr(self, name), 1)
        if self.episode_steps is not None:
            checks.check_int(spell("episode_steps"), self.episode_steps, 1)
        checks.check_int(spell("grasp_steps"), self.grasp_steps, 0)
        checks.check_positive(spell("window_s"), self.window_s)
        checks.check_choice(spell("goal_range"), self.goal_range, tuple(task.GOAL_RANGES))
        checks.check_positive(spell("motion_wrist_kp"), self.motion_wrist_kp)
        if self.flat and self.static_grasp:
            raise ValueError(f"{spell('flat')}=True has no motion synthesis phase to freeze the fingers in "
                             f"({spell('static_grasp')}=True)")

    def motion_steps(self) -> int:
        """Control steps of the motion env's episode: the grasp steps and the stability window's."""
        return self.grasp_steps + metrics.window_steps(TIMESTEP * self.frame_skip, self.window_s)

    def policy_kwargs(self) -> dict:
        """The options a policy trained with this config depends on (what it observes, what its
        actions do, the physics it acts in): an evaluation of the policy keeps them. The others are
        the episode protocol (start, noise, length, goals) and the reward, the evaluation's own.
        A Flat-RL policy's adds ``flat=True`` (it observes the goal and drives the wrist: only the
        flat motion env runs it)."""
        return {name: getattr(self, name) for name in _POLICY_KWARGS} | ({"flat": True} if self.flat else {})


MOTION_KWARGS = ("grasp_steps", "window_s", "goal_range", "flat", "static_grasp", "motion_wrist_kp")  # motion env only
_POLICY_KWARGS = ("features", "goal_space", "wrist_guidance", "action_bound", "base_controller", "object_inertia",
                  "frame_skip")
