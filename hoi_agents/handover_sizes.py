"""The handover agent's network sizes (SPEC §3 "Agent"), torch-free: the run config's ``net`` and the
CLI read them without importing torch.

``NetSizes()`` is SPEC's PointNet++ and MLPs; ``CPU_SIZES`` the smaller set ``hoi train handover``
trains with on this 2-core CPU (its comment says what is shrunk and by how much); ``SMALL_SIZES`` the
smaller still of ``--preset small`` (one scene in minutes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from hoi_gym.tasks.handover import N_POINTS

# SPEC §3: (centres, radius [m], samples, MLP widths after the input); GA-DDPG's code has one more
# hidden layer in SA2 and SA3 ([128, 128, 128, 256], [256, 256, 256, 512])
SA1 = (32, 0.02, 64, (64, 64, 128))
SA2 = (32, 0.04, 128, (128, 256))
SA3_WIDTHS = (256, 512)  # global: all points in one group
FC_WIDTHS = (1024, 512)


@dataclass(frozen=True)
class NetSizes:
    """The sizes of the handover agent's networks; the defaults are SPEC §3's (the thesis's)."""

    points: int = N_POINTS                 # points per cloud the networks see: the env's 1,024, evenly
                                           # subsampled (object / hand shares kept; subsample_points)
    sa1_centres: int = SA1[0]              # SA1 farthest-point centres
    sa1_radius: float = SA1[1]             # SA1 ball radius [m]
    sa1_samples: int = SA1[2]              # SA1 points per ball
    sa1_widths: tuple[int, ...] = SA1[3]   # SA1 MLP widths after its input
    sa2_centres: int = SA2[0]
    sa2_radius: float = SA2[1]
    sa2_samples: int = SA2[2]
    sa2_widths: tuple[int, ...] = SA2[3]
    sa3_widths: tuple[int, ...] = SA3_WIDTHS  # global SA3 MLP widths after its input
    fc_widths: tuple[int, ...] = FC_WIDTHS    # the encoder's FC head; the last is the embedding size
    actor_hidden: int = 256                # the actor's 2 hidden layers
    critic_hidden: int = 256               # each critic's 3 hidden layers (its aux branch: 2)
    hand_points: bool = True               # the networks see the hand's points (False: the object's alone,
                                           # resampled to fill the cloud; the thesis' "w/o hand point cloud")

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """ValueError naming the first size outside its domain as ``spell(name)``."""
        if not (isinstance(self.points, int) and 1 <= self.points <= N_POINTS):
            raise ValueError(f"{spell('points')} must be in [1, {N_POINTS}], got {self.points!r}")
        for name in ("sa1_centres", "sa1_samples", "sa2_centres", "sa2_samples", "actor_hidden", "critic_hidden"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) > 0):
                raise ValueError(f"{spell(name)} must be a positive integer, got {getattr(self, name)!r}")
        if not isinstance(self.hand_points, bool):
            raise ValueError(f"{spell('hand_points')} must be true or false, got {self.hand_points!r}")
        for name in ("sa1_radius", "sa2_radius"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{spell(name)} must be > 0, got {getattr(self, name)!r}")
        for name in ("sa1_widths", "sa2_widths", "sa3_widths", "fc_widths"):
            widths = getattr(self, name)
            if not widths or not all(isinstance(w, int) and w > 0 for w in widths):
                raise ValueError(f"{spell(name)} needs one or more positive widths, got {widths!r}")


# What `hoi train handover` trains with on this CPU (SPEC's sizes: NetSizes(), `--preset spec`), shrunk
# from SPEC's: points 1024 -> 256, SA1 32 -> 16 centres, 64 -> 16 samples, MLP [64, 64, 128] -> [32, 64], SA2
# 32 -> 8 centres, 128 -> 16 samples, [128, 256] -> [64, 128], SA3 [256, 512] -> [128, 256], FC [1024, 512] ->
# [256, 128], hidden layers 256 -> 128 (the radii are SPEC's): actor 1.5M -> 0.2M parameters, critic 1.8M ->
# 0.25M. Its stage-1 update time: benchmarks/handover_training.py, CHANGELOG
CPU_SIZES = NetSizes(points=256, sa1_centres=16, sa1_samples=16, sa1_widths=(32, 64), sa2_centres=8,
                     sa2_samples=16, sa2_widths=(64, 128), sa3_widths=(128, 256), fc_widths=(256, 128),
                     actor_hidden=128, critic_hidden=128)

# `--preset small` (a learning check on one easy scene, tests/test_handover_learning.py): 128 points, one-layer
# MLPs. The test network of tests/test_agents_td3bc.py (64 points, widths 16) stopped 3 cm / 0.1 rad short of
# the expert's standoff and drifted off in 70 episodes (CHANGELOG)
SMALL_SIZES = NetSizes(points=128, sa1_centres=16, sa1_samples=8, sa1_widths=(32,), sa2_centres=8, sa2_samples=8,
                       sa2_widths=(32,), sa3_widths=(64,), fc_widths=(64,), actor_hidden=64, critic_hidden=64)
