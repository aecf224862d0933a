"""The ArtiGrasp envs' one typed config, :class:`ArtiGraspConfig`, and their constants.

``HOI/ArtiGraspHand-v0`` (curriculum stages 1–2) and ``artigrasp_v0.parallel_env`` (stage 3) take
its fields as kwargs; their per-hand task core (:class:`~hoi_gym.envs.artigrasp_core.ArtiGraspCore`)
reads it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hoi_gym import checks
from hoi_gym.grasps.reference import SPLITS
from hoi_gym.grasps.reference_sets import ARCTIC_OBJECTS
from hoi_gym.tasks import artigrasp as task
from hoi_gym.tasks import dgrasp

TIMESTEP = 0.0025  # ArtiGrasp reference sim dt [s]
FRAME_SKIP = 4  # control every 4 sim steps: 10 ms (the reference's control dt)
EPISODE_STEPS = 300  # interpretation: 3 s per training episode (the reference's cfg sets its own per run)
HOLD_KP = 500.0  # wrist translation gain of a hold-static hand (SPEC §2)


@dataclass(frozen=True)
class ArtiGraspConfig:
    """Every option of the ArtiGrasp envs with its SPEC default.

    Episodes: the object (one of ``objects``, drawn uniformly; the default: the bundled set's objects
    with both kinds, :data:`~hoi_gym.grasps.reference_sets.ARCTIC_OBJECTS`; articulation-only
    episodes, ``articulation_prob=1``, may take any of ``ARCTIC_ARTICULATION_OBJECTS``) on the table
    at the base pose its references (the bundled ``split``, unless the env is given ``references``)
    were made in, the hinge at the reference's angle; each hand starts at its
    reference's pre-grasp (``start_qpos``) with D-Grasp's reset noise and lift. A hand that
    articulates gets ω̄ ~ U(``angle_range``) (clipped into the hinge limits), any other ω̄ = 0.
    Actions: residual PD targets on the current joints (51, in [-action_bound, action_bound], times
    ``action_scale`` per joint group, D-Grasp's by default); the wrist is learned (no wrist guidance)
    when articulating; ``wrist_guidance`` biases a grasping hand's wrist towards its reference
    carried by its part, as D-Grasp does.
    """

    objects: tuple[str, ...] = ARCTIC_OBJECTS      # the articulated objects the episodes draw from
    split: str = "train"                     # the bundled references' split they draw from ('train', 'test', 'all')
    articulation_prob: float = 0.5           # one-hand env: the share of episodes on articulation references
    angle_range: tuple[float, float] = task.TRAINING_ANGLES  # ω̄ of an articulating hand: uniform in this [rad]
    reward_weights: task.RewardWeights = task.RewardWeights()  # weights of r_im + r_task
    impulse_cap_per_kg: float = task.IMPULSE_CAP_PER_KG  # λ: the impulse term's cap per kg of m_top + m_base
    wrist_guidance: bool = True              # a grasping hand's wrist guided to its reference (articulating: never)
    articulation_info: bool = True           # I_art in Φ (false: its 9 entries zeroed, the w/o I_art ablation)
    action_bound: float = 1.0                # action space [-b, b]^51
    action_scale: tuple[float, float, float] = dgrasp.ACTION_SCALE_GROUPS  # PD-target lead per action unit:
                                             # wrist position [m], wrist rotation [rad], fingers [rad]
    reset_noise_pos: float = 0.02            # reset noise on the wrist x, y: uniform in ± this [m]
    reset_noise_rot: float = 0.05            # reset noise on the 48 angles: ± this [rad]
    reset_lift: float = dgrasp.RESET_LIFT    # the start wrist this much higher [m]
    hold_kp: float = HOLD_KP                 # wrist translation gain of a hold-static hand (and of a motion hand)
    timestep: float = TIMESTEP               # simulation step [s]
    frame_skip: int = FRAME_SKIP             # simulation steps per control step
    episode_steps: int | None = EPISODE_STEPS  # truncate after this many control steps (None: no limit of its own)
    width: int = 480                         # rgb_array frame width [px]
    height: int = 360                        # rgb_array frame height [px]

    def validate(self) -> None:
        """Raise ValueError / TypeError naming the first field outside its domain."""
        if isinstance(self.objects, str) or not self.objects or not all(isinstance(o, str) for o in self.objects):
            raise TypeError(f"objects must be a non-empty sequence of object names, got {self.objects!r}")
        checks.check_choice("split", self.split, (*SPLITS, "all"))
        checks.check_in_range("articulation_prob", self.articulation_prob, 0.0, 1.0)
        if (not isinstance(self.angle_range, (tuple, list)) or len(self.angle_range) != 2
                or not all(math.isfinite(a) for a in self.angle_range) or self.angle_range[0] > self.angle_range[1]):
            raise ValueError(f"angle_range must be (low, high) with low <= high [rad], got {self.angle_range!r}")
        if not isinstance(self.reward_weights, task.RewardWeights):
            raise TypeError("reward_weights must be a hoi_gym.tasks.artigrasp.RewardWeights, "
                            f"got {type(self.reward_weights).__name__}")
        for name, weight in vars(self.reward_weights).items():  # the terms carry their signs
            checks.check_non_negative(f"reward_weights.{name}", weight)
        checks.check_bool("wrist_guidance", self.wrist_guidance)
        checks.check_bool("articulation_info", self.articulation_info)
        for name in ("impulse_cap_per_kg", "reset_noise_pos", "reset_noise_rot", "reset_lift"):
            checks.check_non_negative(name, getattr(self, name))
        if (not isinstance(self.action_scale, (tuple, list)) or len(self.action_scale) != 3
                or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in self.action_scale)):
            raise ValueError("action_scale must be three positive lead scales (wrist position [m], wrist rotation "
                             f"[rad], fingers [rad]), got {self.action_scale!r}")
        for name in ("action_bound", "hold_kp", "timestep"):
            checks.check_positive(name, getattr(self, name))
        for name in ("frame_skip", "width", "height"):
            checks.check_int(name, getattr(self, name), 1)
        if self.episode_steps is not None:
            checks.check_int("episode_steps", self.episode_steps, 1)
