"""The D-Grasp task core (hoi_gym.envs.dgrasp_core): two cores, one per hand, over one two-hand
scene stepped once per control step, as ArtiGrasp's parallel env will hold them."""

import numpy as np
import pytest

from hoi_gym.envs.base import SimCore
from hoi_gym.envs.dgrasp import DGraspEnv
from hoi_gym.envs.dgrasp_config import FRAME_SKIP, DGraspConfig
from hoi_gym.envs.dgrasp_core import DGraspCore, reset_scene
from hoi_gym.grasps import load_reference_set
from hoi_gym.objects import load_object
from hoi_gym.sim import Floor, Hand, Light, RigidObject, Table, build_scene
from hoi_gym.tasks import dgrasp as task

SIDES = ("right", "left")


@pytest.fixture(scope="module")
def refs():
    """A right and a left reference on the same object, at the same object pose."""
    right = load_reference_set("ycb", "right", "train")[0]
    left = next(r for r in load_reference_set("ycb", "left", "train") if r.object_name == right.object_name)
    assert np.array_equal(left.object_pos, right.object_pos) and np.array_equal(left.object_quat, right.object_quat)
    return {"right": right, "left": left}


def two_hands(refs, motion=False, **options):
    """A SimCore on a table scene with both hands and the references' object, and a core per hand."""
    asset = load_object(refs["right"].object_name)
    sim = SimCore(FRAME_SKIP)
    sim.use("two hands", asset, lambda: build_scene([Floor(), Light(), Table(), Hand("right"), Hand("left"),
                                                    RigidObject(asset)]))
    cores = {side: DGraspCore(DGraspConfig(side=side, **options), sim, motion=motion) for side in SIDES}
    for side, core in cores.items():
        core.load(asset, refs[side])
    reset_scene(sim, refs["right"])
    return sim, cores


def parked(ref) -> np.ndarray:
    """(51,) the label's joints with the wrist 0.6 m aside and 0.3 m up: clear of everything."""
    q = ref.qpos.copy()
    q[:3] += (0.6 if ref.side == "right" else -0.6, 0.0, 0.3)
    return q


def test_a_core_beside_a_parked_hand_sees_what_the_single_hand_env_sees(refs):
    """The right core of the two-hand scene, the left hand parked far away (held there), gives the
    single-hand env's observation, reward and info for the same start and actions: bit for bit at
    the reset, and (MuJoCo's constraint solver iterates on both hands together, so the two
    trajectories part after some steps) to 1e-6 over the first steps."""
    sim, cores = two_hands(refs)
    start = refs["right"].start_qpos
    obs, info = cores["right"].reset(np.random.default_rng(0), start_qpos=start)
    cores["left"].reset(np.random.default_rng(0), start_qpos=parked(refs["left"]), hold_pose=parked(refs["left"]))
    env = DGraspEnv(references=[refs["right"]])
    single_obs, single_info = env.reset(seed=0, options={"reference": 0, "start_qpos": start})
    np.testing.assert_array_equal(obs, single_obs)
    assert info.keys() == single_info.keys()
    for key in info:
        np.testing.assert_array_equal(info[key], single_info[key], err_msg=key)
    rng = np.random.default_rng(1)
    for _ in range(3):
        action = rng.uniform(-1, 1, 51)
        cores["right"].before_step(action)
        cores["left"].before_step(np.zeros(51))
        stable = sim.step()
        (obs, reward, done, info), _ = cores["right"].after_step(stable), cores["left"].after_step(stable)
        single_obs, single_reward, _, truncated, single_info = env.step(action)
        np.testing.assert_allclose(obs, single_obs, rtol=1e-6, atol=1e-8)
        assert reward == pytest.approx(single_reward, rel=1e-6) and done == truncated
        for key in ("achieved_contacts", "target_contacts", "is_success", "sim_unstable"):
            np.testing.assert_array_equal(info[key], single_info[key], err_msg=key)


def test_each_core_reads_and_drives_its_own_hand_only(refs):
    """Moving one hand's joints leaves the other core's hand features (joints, velocities, palm
    pose, keypoints) and the object's pose as they were; a core's actions set its own hand's PD
    targets only; each info carries its own reference's target contacts."""
    sim, cores = two_hands(refs)
    for side, core in cores.items():
        core.reset(np.random.default_rng(SIDES.index(side)))
    hand_fields = ("qpos", "wrist_vel", "finger_vel", "wrist_pos", "wrist_quat", "keypoints", "object_pos",
                   "object_quat")
    for side, other in (SIDES, SIDES[::-1]):
        before = cores[side].state()
        moved = cores[other].hand_qpos()
        moved[:3] += (0.0, 0.0, 0.2)
        moved[6:] += 0.1
        sim.scene.set_hand_qpos(other, moved)  # also mj_forward
        after = cores[side].state()
        for name in hand_fields:
            np.testing.assert_array_equal(getattr(after, name), getattr(before, name), err_msg=f"{side}: {name}")
        assert not np.array_equal(cores[other].state().keypoints, before.keypoints)

    rng = np.random.default_rng(2)
    for _ in range(4):
        actions = {side: rng.uniform(-1, 1, 51) for side in SIDES}
        for side in SIDES:
            other = sim.scene.hands[SIDES[1 - SIDES.index(side)]].actuators
            ctrl = sim.data.ctrl[other].copy()
            cores[side].before_step(actions[side])
            np.testing.assert_array_equal(sim.data.ctrl[other], ctrl)  # the other hand's targets untouched
        stable = sim.step()
        for side, core in cores.items():
            obs, reward, done, info = core.after_step(stable)
            assert obs.shape == (task.FEATURE_DIM,) and np.isfinite(obs).all() and not done
            assert reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")))
            np.testing.assert_array_equal(info["target_contacts"], refs[side].target_contacts)
            np.testing.assert_array_equal(obs[task.FEATURE_LAYOUT["qpos"]], core.hand_qpos().astype(np.float32))


def test_two_motion_cores_drop_the_table_once_and_raise_their_own_wrist_gains(refs):
    """Both hands switch to motion synthesis at the same step: the table drops 1 m once (the drop
    is idempotent), each core raises its own wrist's gain, and the next episode's reset_scene puts
    the gains back."""
    sim, cores = two_hands(refs, motion=True, grasp_steps=2)
    model, data, table = sim.model, sim.data, sim.scene.table
    for side, core in cores.items():
        core.reset(np.random.default_rng(SIDES.index(side)))
    kp = {side: model.actuator_gainprm[sim.scene.hands[side].actuators[0], 0] for side in SIDES}
    for step in range(3):
        for core in cores.values():
            core.before_step(np.zeros(51))
        stable = sim.step()
        infos = [core.after_step(stable)[3] for core in cores.values()]
        assert [i["phase"] for i in infos] == ["grasp" if step < 2 else "motion"] * 2
    assert data.mocap_pos[table.mocap, 2] == model.body_pos[table.body, 2] - 1.0
    for side, core in cores.items():
        assert model.actuator_gainprm[core.hand.actuators[0], 0] == core.config.motion_wrist_kp != kp[side]
        assert len(core.object_track) == 2  # the switch and one motion step
    reset_scene(sim, refs["right"])
    assert all(model.actuator_gainprm[sim.scene.hands[s].actuators[0], 0] == kp[s] for s in SIDES)
    assert data.mocap_pos[table.mocap, 2] == model.body_pos[table.body, 2]

