"""Random arm starts of the handover's stage-1 training (SPEC §3: "70% of episodes start from a random
arm pose 0.2–0.5 m from the object"; GA-DDPG's ``randomize_arm_init``), for
``HandoverEnv.reset(options={"arm": joints})``.

A start is drawn on the env's current scene (the human and the object where the last reset put
them; the robot is not moved): the end-effector (Panda ``hand`` frame) at a distance in [near,
far] from the object's position, in a cone of half-angle ``cone`` around the line from the object to
the arm's shoulder, its approach axis (and so the wrist camera) pointing at the object, its roll
the home orientation's turned onto that axis plus a uniform angle in ±``roll``. It is kept when the
env's IK (run to convergence from the home joints) reaches it within 5 mm / 0.05 rad with every
joint inside its limits, the open gripper keeps ``clearance`` from the human hand, the object and
the table, and no robot link touches anything but the robot at those joints.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym import checks
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.robot import PandaController, reset_panda
from hoi_gym.robot.layout import HOME_JOINTS, PANDA_BASE_POS
from hoi_gym.sim.clearance import GripperProbe
from hoi_gym.sim.collision import collision_geoms

SHOULDER = np.array(PANDA_BASE_POS) + (0.0, 0.0, 0.333)  # joint 2's axis height above the base (Franka's URDF)
IK_PERIOD, IK_ITERATIONS = 3.0, 60  # one solve may move each joint up to 3 s of its velocity limit
REACH_TOLERANCE = (0.005, 0.05)  # [m], [rad]


class ArmStartSampler:
    """``sampler(env, rng) -> joints (7,) [rad] | None`` (None: no start found in ``attempts`` draws;
    module docstring). Lengths in m, angles in rad. Reads the env's model and data, changes neither;
    keeps an IK solver, a gripper probe and a scratch MjData per model."""

    def __init__(self, near: float = 0.2, far: float = 0.5, cone: float = np.pi / 3, roll: float = np.pi / 4,
                 clearance: float = 0.02, attempts: int = 20):
        self.near, self.far = checks.check_positive("near", near), checks.check_positive("far", far)
        if far < near:
            raise ValueError(f"far must be >= near, got near {near}, far {far}")
        self.cone = checks.check_in_range("cone", cone, 0.0, np.pi)
        self.roll = checks.check_in_range("roll", roll, 0.0, np.pi)
        self.clearance = checks.check_non_negative("clearance", clearance)
        self.attempts = checks.check_int("attempts", attempts, 1)
        self._tools: dict[int, tuple[PandaController, GripperProbe, mujoco.MjData, np.ndarray]] = {}

    def __call__(self, env: HandoverEnv, rng: np.random.Generator) -> np.ndarray | None:
        env = env.unwrapped
        _, probe, _, home_rot = self._tools_of(env)
        m, d = env.model, env.data
        obstacles = np.concatenate([collision_geoms(m, [*env.hand.link_bodies, env.object_body]), [env.table_geom]])
        target = env.object_pose()[0]
        axis = (SHOULDER - target) / np.linalg.norm(SHOULDER - target)
        for _ in range(self.attempts):
            direction = _in_cone(axis, self.cone, rng)
            pos = target + rng.uniform(self.near, self.far) * direction
            look = Rotation.align_vectors([-direction], [home_rot[:, 2]])[0]  # home's approach axis onto -direction
            rot = (Rotation.from_rotvec(rng.uniform(-self.roll, self.roll) * -direction) * look).as_matrix() @ home_rot
            if probe.distances(d, pos[None], rot[None], obstacles, self.clearance + 0.01)[0] < self.clearance:
                continue
            joints = self.reach(env, pos, rot)
            if joints is not None:
                return joints
        return None

    def reach(self, env: HandoverEnv, pos: np.ndarray, rot: np.ndarray) -> np.ndarray | None:
        """The arm joints (7,) [rad] that put the end-effector at the world pose (pos (3,), rot (3, 3)):
        the env's IK to convergence from home, within ``REACH_TOLERANCE``, no robot link touching
        anything but the robot there (the scene as the env's data has it); None if not."""
        env = env.unwrapped
        ik, _, scratch, _ = self._tools_of(env)
        joints = ik.joint_targets(env.data, pos, Rotation.from_matrix(rot).as_quat(scalar_first=True),
                                  start=np.array(HOME_JOINTS))
        error_pos, error_rot = ik.residual()
        if error_pos > REACH_TOLERANCE[0] or error_rot > REACH_TOLERANCE[1]:
            return None
        robot = set(env.panda.collision_geoms.tolist())
        return None if _touches_other(env.model, env.data, scratch, env.panda, joints, robot) else joints

    def _tools_of(self, env: HandoverEnv):
        key = id(env.model)
        if key not in self._tools:
            m = env.model
            scratch = mujoco.MjData(m)
            reset_panda(m, scratch, env.panda)
            home_rot = scratch.xmat[env.panda.hand_body].reshape(3, 3).copy()
            self._tools[key] = (PandaController(m, env.panda, iterations=IK_ITERATIONS, period=IK_PERIOD),
                                GripperProbe(m, env.panda), scratch, home_rot)
        return self._tools[key]


def _in_cone(axis: np.ndarray, half_angle: float, rng: np.random.Generator) -> np.ndarray:
    """A unit vector (3,) uniform on the spherical cap of ``half_angle`` around the unit ``axis``."""
    cos = rng.uniform(np.cos(half_angle), 1.0)
    phi = rng.uniform(0.0, 2 * np.pi)
    local = np.array([np.sqrt(1 - cos**2) * np.cos(phi), np.sqrt(1 - cos**2) * np.sin(phi), cos])
    return Rotation.align_vectors([axis], [[0.0, 0.0, 1.0]])[0].apply(local)


def _touches_other(m: mujoco.MjModel, d: mujoco.MjData, scratch: mujoco.MjData, panda, joints: np.ndarray,
                   robot: set[int]) -> bool:
    """Whether, with the scene as in ``d`` and the arm at ``joints``, a robot geom touches a geom not the robot's."""
    scratch.qpos[:] = d.qpos
    scratch.mocap_pos[:], scratch.mocap_quat[:] = d.mocap_pos, d.mocap_quat
    scratch.qpos[panda.arm_qpos] = joints
    mujoco.mj_fwdPosition(m, scratch)  # kinematics and collision
    pairs = scratch.contact.geom[:scratch.ncon]
    return any((a in robot) != (b in robot) for a, b in pairs.tolist())
