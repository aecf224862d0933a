"""Synthetic subjects: motion styles of the humans who hand objects over.

HandoverSim's subjects are ten people captured in DexYCB; ours are drawn: each :class:`Subject` is a
handedness and a distribution of where and how it hands over (location and height, speed, a wrist
turn habit, hesitation). Frames: HandoverSim's (:mod:`hoi_gym.robot.layout`): the robot at
y = −0.50 facing +y, the human across the table on the +y side, facing −y (so the human's right is −x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoi_gym.hand import SIDES

HANDOVER_CENTRE = (0.61, 0.02, 1.12)  # mean object position at the handover [m]: above the table's robot half


@dataclass(frozen=True)
class Subject:
    """One motion style. ``location`` (3,): the subject's mean object position at the handover
    [m, world]; ``spread`` (3,): half-widths of the uniform draw around it; ``speed``: durations
    divide by it (1 = reach 1.1 s, close 0.5 s, carry 1.3 s); ``turn``: mean yaw [rad] the subject
    gives the object on the way (about world z), ``turn_spread`` its half-width; ``hesitation``:
    probability of a pause during the carry, ``pause`` its length [s]."""

    name: str
    side: str
    location: tuple[float, float, float]
    spread: tuple[float, float, float]
    speed: float
    turn: float
    turn_spread: float
    hesitation: float
    pause: float

    def __post_init__(self) -> None:
        if self.side not in SIDES:
            raise ValueError(f"Subject.side must be one of {SIDES}, got {self.side!r}")
        if not self.speed > 0 or not 0 <= self.hesitation <= 1 or self.pause < 0:
            raise ValueError(f"Subject {self.name!r}: speed must be > 0, hesitation in [0, 1], pause >= 0")


def make_subjects(n: int, seed: int = 0) -> list[Subject]:
    """``n`` subjects drawn from ``seed``, alternately right- and left-handed, named
    ``synthetic/<seed>/<i>``: handover location within ±(8, 6, 10) cm of :data:`HANDOVER_CENTRE`,
    spread 2–5 cm, speed 0.75–1.3, turn habit ±0.4 rad (spread 0.1–0.3), hesitation 0–0.5 with
    pauses of 0.2–0.8 s."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"make_subjects: n must be a positive integer, got {n!r}")
    rng = np.random.default_rng(seed)
    subjects = []
    for i in range(n):
        location = np.array(HANDOVER_CENTRE) + rng.uniform(-1, 1, 3) * (0.08, 0.06, 0.10)
        subjects.append(Subject(
            name=f"synthetic/{seed}/{i}", side=SIDES[i % 2], location=tuple(location.round(4).tolist()),
            spread=tuple(rng.uniform(0.02, 0.05, 3).round(4).tolist()), speed=float(rng.uniform(0.75, 1.3)),
            turn=float(rng.uniform(-0.4, 0.4)), turn_spread=float(rng.uniform(0.1, 0.3)),
            hesitation=float(rng.uniform(0.0, 0.5)), pause=float(rng.uniform(0.2, 0.8))))
    return subjects
