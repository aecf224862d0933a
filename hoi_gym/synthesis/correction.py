"""Offline label correction (the Label+IK baseline of D-Grasp): move each finger's joints so that
its target-contact links rest on the object surface, removing gaps and penetrations, wrist fixed.

Per finger, damped Gauss-Newton on the signed link-object distances (MuJoCo's mj_geomDistance), with
a finite-difference Jacobian over that finger's 9 hinges, clipped to the joint limits.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_gym import frames
from hoi_gym.grasps.reference import GraspReference
from hoi_gym.hand import joint_limits
from hoi_gym.objects.asset import ObjectAsset
from hoi_gym.sim.contacts import link_distances, link_of_geom
from hoi_gym.sim.scene import hand_object_scene

REACH = 0.015  # only target links within this distance of the surface are pulled onto it [m]


def correct_reference(ref: GraspReference, obj: ObjectAsset, iterations: int = 12, damping: float = 1e-4,
                      step: float = 1e-4) -> GraspReference:
    """The label with finger angles corrected so its target-contact links touch the object; its
    keypoints are recomputed and ``quality`` gains ``ik_gap_before_mm`` / ``ik_gap_after_mm`` (mean
    absolute distance of those links to the surface)."""
    scene = hand_object_scene(hands=(ref.side,), objects=[obj], object_poses=[(ref.object_pos, ref.object_quat)],
                        table=False, floor=False, fixed_objects=True)
    m, d = scene.model, scene.data
    hand = scene.hands[ref.side]
    body = scene.object_body_id(obj.name)
    collide = (m.geom_contype > 0) | (m.geom_conaffinity > 0)
    object_geoms = np.flatnonzero((m.geom_bodyid == body) & collide)
    geom_link = link_of_geom(m, hand)
    limits = joint_limits(ref.side)
    q = ref.qpos.copy()

    def distances(qpos: np.ndarray, links: np.ndarray) -> np.ndarray:
        d.qpos[hand.qpos] = qpos
        mujoco.mj_kinematics(m, d)
        hand_geoms = np.flatnonzero(np.isin(geom_link, links) & collide)
        return link_distances(m, d, hand_geoms, geom_link, object_geoms, 1.0)[0][links]

    targets = np.flatnonzero(ref.target_contacts)
    before = distances(q, targets)
    active = targets[np.abs(before) <= REACH]
    for finger in range(5):
        links = active[(active >= 1 + 3 * finger) & (active < 4 + 3 * finger)]
        if len(links) == 0:
            continue
        dofs = 6 + 9 * finger + np.arange(9)
        for _ in range(iterations):
            r = distances(q, links)
            if np.abs(r).max() < 1e-4:
                break
            jac = np.empty((len(links), 9))
            for k, dof in enumerate(dofs):
                probe = q.copy()
                probe[dof] += step
                jac[:, k] = (distances(probe, links) - r) / step
            delta = -np.linalg.solve(jac.T @ jac + damping * np.eye(9), jac.T @ r)
            q[dofs] = np.clip(q[dofs] + delta, limits[dofs, 0], limits[dofs, 1])
    after = distances(q, targets)
    d.qpos[hand.qpos] = q
    mujoco.mj_kinematics(m, d)
    keypoints = frames.to_local(scene.keypoints(ref.side), ref.object_pos, ref.object_quat)
    quality = {**ref.quality, "ik_gap_before_mm": 1000.0 * float(np.abs(before).mean()) if len(before) else 0.0,
               "ik_gap_after_mm": 1000.0 * float(np.abs(after).mean()) if len(after) else 0.0}
    return ref.replace(finger_pose=q[6:], keypoints=keypoints, quality=quality)
