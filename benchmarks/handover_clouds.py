"""HOI/Handover-v0's wrist-camera clouds per camera size over a scripted approach: the object and
hand points each size sees by hand-object distance, how closely the object's points cover its
visible surface (the median distance from a point of HandoverSim's 224 x 224 cloud to the nearest
one of the size's), and the ms per frame of the ray cast (which casts only the rays that can meet
the object or the hand). The env's default size is chosen from these (issue 14: a frame within
about 1 ms, the cloud still useful near grasp distance).

The approach, on the first ``--scenes`` scenes of the bundled s0 test set: once the human has
stopped (sequential setting), the gripper turns its approach axis horizontally towards the object
and closes in, at most 5 cm an action, to standoffs of 40, 30, 24, 20, 18 and 15 cm between the
end-effector frame and the object's centre. Every size sees the same states (copied into an env
of that camera size). Prints ``name: value`` lines; "near" is a hand-object distance of
0.15-0.22 m (the grasp phase starts from about 0.18 m), "far" 0.30-0.45 m.

    python benchmarks/handover_clouds.py [--scenes 16]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from hoi_gym.envs import HandoverEnv
from hoi_gym.envs.handover import OBJECT_CLASS
from hoi_gym.human.sets import load_handover_set
from hoi_gym.robot.layout import ACTION_PERIOD

SIZES = (16, 24, 32, 48, 64)
REFERENCE = 224  # HandoverSim's camera
STANDOFFS = (0.40, 0.30, 0.24, 0.20, 0.18, 0.15)  # [m]
STEP = 0.05  # [m] per action
BANDS = {"near": (0.15, 0.22), "mid": (0.22, 0.30), "far": (0.30, 0.45)}


def facing(ee_pos: np.ndarray, target: np.ndarray) -> np.ndarray:
    """wxyz quaternion of a gripper at ``ee_pos`` whose approach axis (z) points horizontally at
    ``target``, its closing axis (x) horizontal too."""
    z = target - ee_pos
    z[2] = 0.0
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 0.0, 1.0], z)
    xyzw = Rotation.from_matrix(np.stack([x, np.cross(z, x), z], axis=1)).as_quat()
    return np.roll(xyzw, 1)


def approach(env: HandoverEnv):
    """Yields after each action of the scripted approach (module docstring) on ``env``'s episode."""
    while not env.human_stopped:
        env.step(np.zeros(6, np.float32))
    target = env.object_pose()[0]
    quat = facing(env.ee_pose()[0], target)
    axis = Rotation.from_quat(np.roll(quat, -1)).as_matrix()[:, 2]
    for standoff in STANDOFFS:
        goal = target - standoff * axis
        for _ in range(12):
            gap = goal - env.ee_pose()[0]
            if np.linalg.norm(gap) < 0.01:
                break
            ended = env.move_to(env.ee_pose()[0] + gap * min(1.0, STEP / np.linalg.norm(gap)), quat, closed=False,
                                duration=ACTION_PERIOD)
            if ended:
                return
            yield


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, default=16)
    args = parser.parse_args()
    scenes = load_handover_set("ycb", "s0", "test")[:args.scenes]
    env = HandoverEnv(scenes=scenes, setting="sequential")
    cameras = {size: HandoverEnv(scenes=scenes, camera_size=size) for size in (*SIZES, REFERENCE)}
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    rows = []  # per frame: distance, then per size object points, hand points, coverage gap, seconds
    for k in range(len(scenes)):
        env.reset(seed=k, options={"scene": k})
        for camera in cameras.values():
            camera.reset(seed=k, options={"scene": k})
        for _ in approach(env):
            state = np.empty(mujoco.mj_stateSize(env.model, spec))
            mujoco.mj_getState(env.model, env.data, state, spec)
            clouds = {}
            for size, camera in cameras.items():
                mujoco.mj_setState(camera.model, camera.data, state, spec)
                mujoco.mj_forward(camera.model, camera.data)
                start = time.perf_counter()
                clouds[size] = camera.wrist_cloud(), time.perf_counter() - start
            reference = clouds[REFERENCE][0]
            reference = reference.points[reference.classes == OBJECT_CLASS]
            row = [np.linalg.norm(env.object_pose()[0] - env.ee_pose()[0])]
            for size in SIZES:
                cloud, seconds = clouds[size]
                seen = cloud.points[cloud.classes == OBJECT_CLASS]
                gap = np.median(cKDTree(seen).query(reference)[0]) if len(seen) and len(reference) else np.nan
                row += [len(seen), int(np.sum(cloud.classes != OBJECT_CLASS)), gap, seconds]
            rows.append(row)
    rows = np.array(rows)
    print(f"frames: {len(rows)}")
    for band, (lo, hi) in BANDS.items():
        at = rows[(rows[:, 0] >= lo) & (rows[:, 0] < hi)]
        print(f"{band}_frames: {len(at)}")
        for i, size in enumerate(SIZES):
            objects, hands, gaps, seconds = at[:, 1 + 4 * i:5 + 4 * i].T
            print(f"{band}_{size}_object_points_median: {np.median(objects):.0f}")
            print(f"{band}_{size}_object_points_min: {objects.min():.0f}")
            print(f"{band}_{size}_hand_points_median: {np.median(hands):.0f}")
            print(f"{band}_{size}_coverage_mm_median: {1e3 * np.nanmedian(gaps):.1f}")
            print(f"{band}_{size}_raycast_ms_median: {1e3 * np.median(seconds):.2f}")


if __name__ == "__main__":
    main()
