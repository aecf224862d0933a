"""Finger poses (45,) of the grasp reference generator: the open pre-shape with the thumb in
opposition (or flat in the palm plane), the thumb standing off the palm, the fully closed pose
the closing motion heads for, and the precision pinch (thumb, index and middle tips meeting at
PINCH_POINT) with its opening (see hoi_gym.hand.poses for the index layout; z is flexion for the
four fingers, the thumb opposes with J2 x and flexes with its x/z hinges)."""

from __future__ import annotations

import numpy as np

from hoi_gym.hand.poses import clip_fingers
from hoi_gym.hand.poses import finger_index as fi

THUMB = 4


def preshape(spread: float = 0.0, thumb_flat: bool = False) -> np.ndarray:
    """Open hand ready to grasp: fingers lightly flexed, thumb opposed (``thumb_flat``: in the palm
    plane, adducted alongside the index finger, out of the way of palm contact and of the table);
    ``spread`` [rad] fans the fingers apart (index +, little -)."""
    pose = np.zeros(45)
    for f, fan in zip(range(4), (1.0, 0.3, -0.4, -1.0)):
        pose[fi(f, 0, 1)] = spread * fan
        pose[fi(f, 0, 2)] = 0.15
        pose[fi(f, 1, 2)] = 0.15
        pose[fi(f, 2, 2)] = 0.1
    pose[fi(THUMB, 0, 0)] = 0.0 if thumb_flat else 0.9
    pose[fi(THUMB, 0, 1)] = -0.8 if thumb_flat else -0.35
    return clip_fingers(pose)


def thumb_standoff(fingers: np.ndarray, opposition: float) -> np.ndarray:
    """``fingers`` (45,) with the thumb at the closed pose except CMC opposition (J2 x) =
    ``opposition`` [rad] and its three y hinges raised to 0.8, 0.5, 0.5, past the closed pose. The
    tip then stands 7-10 cm in front of the palm beside the wrist (palm frame x ~ +0.02), and
    heading for :func:`closed` sweeps it forwards along -x (to x ~ -0.11), against an object that
    the curling fingers push towards the wrist (+x)."""
    pose = fingers.copy()
    thumb = slice(fi(THUMB, 0, 0), fi(THUMB, 2, 2) + 1)
    pose[thumb] = closed()[thumb]
    pose[fi(THUMB, 0, 0)] = opposition
    pose[fi(THUMB, 0, 1)] = 0.8
    pose[fi(THUMB, 1, 1)] = 0.5
    pose[fi(THUMB, 2, 1)] = 0.5
    return clip_fingers(pose)


def closed() -> np.ndarray:
    """Where each closing joint is heading (joints that equal the pre-shape do not move)."""
    pose = preshape()
    for f in range(4):
        pose[fi(f, 0, 2)] = 1.5
        pose[fi(f, 1, 2)] = 1.55
        pose[fi(f, 2, 2)] = 1.35
    # thumb: full opposition sweeps the tip across the front of the palm to about (-0.11, -0.06,
    # 0.0) (palm frame, below the middle finger's base); its x flexion hinges would instead turn
    # it back into the palm, so they stay nearly straight (fit by FK to that target)
    pose[fi(THUMB, 0, 0)] = 1.57
    pose[fi(THUMB, 0, 1)] = -0.41
    pose[fi(THUMB, 0, 2)] = 0.25
    pose[fi(THUMB, 1, 0)] = -0.16
    pose[fi(THUMB, 1, 1)] = 0.22
    pose[fi(THUMB, 1, 2)] = 0.08
    pose[fi(THUMB, 2, 0)] = 0.05
    return clip_fingers(pose)


PINCH_POINT = np.array([-0.10, -0.06, 0.0])  # where the pinch's tips meet: wrist frame, right hand [m]
PINCH_OPENING = 0.3  # pinch_open: this fraction of the way back to the power grasp's opening


def pinch() -> np.ndarray:
    """Where a precision pinch's closing heads: the thumb, index and middle tips within 5 mm of
    PINCH_POINT (fit by FK, the index and middle aimed 4 mm onto each other's side so that both
    keep pressing on a small object), ring and little curled as in :func:`closed`."""
    pose = closed()
    hinges = lambda f: [fi(f, 0, 0), fi(f, 0, 1), fi(f, 0, 2), fi(f, 1, 2), fi(f, 2, 2)]  # J2 x, y, z; J1 z; J0 z
    pose[hinges(0)] = (0.25, -0.8, 0.716, 0.692, 0.835)  # index: rolled, adducted towards the middle, half flexed
    pose[hinges(1)] = (-0.25, 0.598, 0.668, 0.845, 0.977)  # middle: towards the index
    pose[fi(THUMB, 0, 0):fi(THUMB, 2, 2) + 1] = (1.384, -0.375, 0.008, -0.011, 0.206, 0.235, 0.216, -0.001, 0.237)
    return clip_fingers(pose)


def pinch_open() -> np.ndarray:
    """The open pinch the closing starts from: PINCH_OPENING of the way from :func:`pinch` to its
    index and middle at the pre-shape's flexion and its thumb at the 1.2 rad stand-off (index,
    middle and thumb tips 2.5, 2.9 and 4.4 cm from PINCH_POINT)."""
    target = pinch()
    opening = target.copy()
    for f in (0, 1):
        for j in range(3):
            opening[fi(f, j, 2)] = preshape()[fi(f, j, 2)]
    opening = thumb_standoff(opening, 1.2)
    return target + PINCH_OPENING * (opening - target)
