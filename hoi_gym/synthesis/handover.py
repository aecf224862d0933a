"""Synthetic handovers (SynH2R, SPEC §4, first version: kinematic): for an object and a subject,
place the object on HandoverSim's table, grasp it from the human's side with the grasp generator
(conditioned on an approach direction, so the robot's side stays free), and draw where and how the
subject hands it over; :func:`hoi_gym.human.expand` turns the plan into a replayable scene.

Frames: HandoverSim's world (:mod:`hoi_gym.robot.layout`); the human is on the +y side, facing −y.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hoi_gym import frames
from hoi_gym.synthesis.generator import GeneratorConfig, generate, relabel
from hoi_gym.hand import open_pose
from hoi_gym.human import HandoverPlan, Subject
from hoi_gym.objects import ObjectAsset
from hoi_gym.robot.layout import TABLE_CENTER_XY, TABLE_TOP_Z

OBJECT_AREA = ((-0.12, 0.12), (0.02, 0.20))  # object start x, y around the table centre [m] (human's half)
APPROACH = np.array([0.0, 1.0, 0.7])  # the hand comes from the human's side, from above (world, unnormalized)
APPROACH_JITTER = 0.25  # per try k the direction's noise grows to (k + 1) times this (unnormalized)
REST = (0.25, 0.72, 1.02)  # rest wrist: |x offset| from the table centre (right hand at -x), y, z [m]
GRASP_TRIES = 4  # generator seeds tried on the table, then as many without it, before a plan gives up


def plan_handover(asset: ObjectAsset, subject: Subject, rng: np.random.Generator,
                  config: GeneratorConfig | None = None) -> HandoverPlan | None:
    """A handover of ``asset`` by ``subject`` drawn from ``rng``; None if the generator finds no grasp
    from the human's side in ``GRASP_TRIES`` seeds on the table, nor in as many without it (the
    bundled references' fallback for thin objects lying flat; ``meta["table"]`` says which)."""
    object_pos = np.array([TABLE_CENTER_XY[0] + rng.uniform(*OBJECT_AREA[0]),
                           TABLE_CENTER_XY[1] + rng.uniform(*OBJECT_AREA[1]), TABLE_TOP_Z])
    object_quat = frames.quat_from_rpy([0.0, 0.0, rng.uniform(-np.pi, np.pi)])
    ref = _grasp_from_human_side(asset, subject.side, object_quat, rng, config)
    if ref is None:
        return None
    grasp = relabel(ref.qpos, ref.object_pos, ref.object_quat, object_pos, object_quat)
    pregrasp = relabel(ref.start_qpos, ref.object_pos, ref.object_quat, object_pos, object_quat)
    rest = pregrasp.copy()
    rest[:3] = (TABLE_CENTER_XY[0] + (-REST[0] if subject.side == "right" else REST[0]), REST[1], REST[2])
    rest[6:] = open_pose()
    handover_pos = np.array(subject.location) + rng.uniform(-1.0, 1.0, 3) * subject.spread
    turn = subject.turn + rng.uniform(-subject.turn_spread, subject.turn_spread)
    handover_quat = frames.quat_of(frames.rotation(frames.quat_from_rpy([0.0, 0.0, turn])) * frames.rotation(object_quat))
    paused = rng.uniform() < subject.hesitation
    return HandoverPlan(
        subject.side, asset.name, subject.name, object_pos, object_quat, grasp, pregrasp, rest, handover_pos,
        handover_quat, reach=1.1 / subject.speed, close=0.5 / subject.speed, carry=1.3 / subject.speed,
        pause=subject.pause if paused else 0.0, pause_at=float(rng.uniform(0.3, 0.7)),
        meta={"grasp_seed": float(ref.quality["seed"]), "table": float(ref.quality["table"])})


def _grasp_from_human_side(asset: ObjectAsset, side: str, object_quat: np.ndarray, rng: np.random.Generator,
                           config: GeneratorConfig | None):
    """A generated grasp whose approach (object → hand) points to the human's side, from above, in
    the object frame of the object turned by ``object_quat``; its ``quality["seed"]`` records the
    generator seed. None after ``GRASP_TRIES`` seeds with the table and as many without."""
    to_object = frames.rotation(object_quat).inv()
    base = config or GeneratorConfig()
    for k in range(2 * GRASP_TRIES):
        config = base if k < GRASP_TRIES else dataclasses.replace(base, table=False)
        direction = APPROACH / np.linalg.norm(APPROACH) + rng.normal(0.0, APPROACH_JITTER * (k % GRASP_TRIES + 1), 3)
        direction[1] = abs(direction[1])  # always from the human's side
        seed = int(rng.integers(2**31))
        try:
            refs = generate(asset, side=side, approach=to_object.apply(direction), n=1, seed=seed, config=config)
        except RuntimeError as err:  # no candidate passed
            if "passed the quality" not in str(err):
                raise
            continue
        if refs:
            return refs[0].replace(quality={**refs[0].quality, "seed": float(seed)})
    return None
