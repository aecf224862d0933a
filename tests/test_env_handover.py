"""HOI/Handover-v0: spaces, the replayed human, the release and status rules on scripted robots, the
grasp phase, point clouds (ray cast vs rendered, noise, mislabelling), conformance (Gymnasium,
TorchRL, SB3), determinism, pickling, bad input, blow-ups, rendering."""

import inspect
import pickle
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hoi_gym  # noqa: F401  (registers the ids)
from hoi_gym import frames
from hoi_gym.envs import HandoverEnv, grasp_and_retreat, handover, render_points
from hoi_gym.envs.handover import NO_TOUCH
from hoi_gym.hand import open_pose
from hoi_gym.human import HandoverScene, expand, make_subjects, save_scene
from hoi_gym.objects import load_object
from hoi_gym.robot import PandaIndex, reset_panda
from hoi_gym.robot.layout import GOAL_CENTER, GOAL_RADIUS, HOME_JOINTS, TABLE_TOP_Z
from hoi_gym.sim import Panda, collision, new_spec
from hoi_gym.synthesis.handover import plan_handover
from hoi_gym.tasks.handover import CLOSE_TIME, GRASP_STANDOFF

ZERO = np.zeros(6, np.float32)
FORWARD = np.array([0, 0, 1, 0, 0, 0], np.float32)  # 6 cm along the gripper's approach axis
BOX = "ycb/009_gelatin_box"  # 2.8 cm thin along the world x, the gripper's closing axis at home
ASIDE = (0.95, 0.72, 1.02)  # a wrist position beside the table on the human's side, clear of the robot


def still(object_name, object_pos, wrist=ASIDE, side="right"):
    """A scene in which nothing moves: the open hand at ``wrist``, the object at ``object_pos`` (upright)."""
    q = np.zeros(51)
    q[:3], q[6:] = wrist, open_pose()
    return HandoverScene(side, object_name, "still", 0.1, np.repeat(q[None], 2, 0), np.repeat([object_pos], 2, 0),
                         np.repeat([[1.0, 0.0, 0.0, 0.0]], 2, 0), 0.0)


@pytest.fixture(scope="module")
def home():
    """The gripper at home: TCP position (3,) and approach axis (3,), world."""
    spec = new_spec()
    Panda().add(spec)
    m = spec.compile()
    d = mujoco.MjData(m)
    p = PandaIndex.of(m)
    reset_panda(m, d, p)
    return d.site_xpos[p.tcp_site].copy(), d.xmat[p.hand_body].reshape(3, 3)[:, 2].copy()


@pytest.fixture(scope="module")
def held_box(home):
    """The box held still by the human where the grasp phase's fingers close on its near end."""
    tcp, axis = home
    lo, hi = load_object(BOX).visual.bounds
    return still(BOX, tcp + (GRASP_STANDOFF + 0.035) * axis - (lo + hi) / 2)


@pytest.fixture(scope="module")
def synthetic():
    """Two synthesized handovers of a can, by a right- and a left-handed subject."""
    can = load_object("ycb/005_tomato_soup_can")
    plans = [plan_handover(can, s, np.random.default_rng(k)) for k, s in enumerate(make_subjects(2, seed=0))]
    return [expand(p) for p in plans]


@pytest.fixture(scope="module")
def sequential(synthetic):
    return HandoverEnv(scenes=synthetic)


def test_spaces_and_the_first_observation(sequential):
    env = sequential
    assert env.action_space == gym.spaces.Box(-1, 1, (6,), np.float32)
    assert set(env.observation_space) == {"points", "joints", "gripper_width", "ee_pose"}
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    points = obs["points"]
    assert points.shape == (1024, 5) and points.dtype == np.float32
    np.testing.assert_array_equal(points[:, 3:].sum(axis=1), 1.0)  # one class per point
    counts = points[:, 3:].sum(axis=0)
    assert counts.tolist() in ([896, 128], [1024, 0])  # object + hand, or all object
    np.testing.assert_allclose(obs["joints"], HOME_JOINTS, atol=1e-6)
    np.testing.assert_allclose(obs["gripper_width"], [0.08], atol=1e-6)
    pos, quat = env.ee_pose()
    np.testing.assert_allclose(obs["ee_pose"], np.concatenate([pos, quat]), atol=1e-6)
    assert info == {"status": "running", "is_success": False, "reward_success": 0.0, "released": False,
                    "human_stopped": False, "time": 0.0, "object_name": "ycb/005_tomato_soup_can",
                    "sim_unstable": False}
    # the points are in the end-effector frame: the wrist cloud, moved there, contains them
    cloud = env.wrist_cloud()
    d, cam = env.data, env.panda.camera
    world = frames.to_world(cloud.points, d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3))
    local = frames.to_local(world[cloud.classes == 1], pos, quat)
    observed = points[points[:, 3] == 1, :3]
    gap = np.linalg.norm(observed[:, None] - local[None], axis=2).min(axis=1)
    assert np.all(gap < 1e-5)


def test_the_human_is_replayed_and_the_object_tracked_without_touching_anything(sequential):
    env = sequential
    env.reset(seed=0, options={"scene": 0})
    human = env.human_scene
    for _ in range(12):
        env.step(ZERO)
        assert env.touches() == NO_TOUCH and env.data.ncon == 0  # the held object and the hand touch the robot only
    q, pos, quat = human.frame(env.time - 0.001)  # set before the last physics step
    np.testing.assert_allclose(env.data.qpos[env.hand.qpos], q, atol=1e-3)  # one step of its own velocity later
    obj_pos, obj_quat = env.object_pose()
    assert np.linalg.norm(obj_pos - pos) < 0.006 and frames.geodesic_angle(obj_quat, quat) < 0.01  # 5 ms behind


def test_the_last_cloud_of_a_class_is_kept_when_the_camera_loses_it(held_box):
    env = HandoverEnv(scenes=[held_box])  # the human has stopped already: the robot may move
    env.reset(seed=0)
    turn = np.array([0, 0, 0, 1, 0, 0], np.float32)  # 30 degrees about the gripper's x per step
    for _ in range(3):
        obs, *_ = env.step(turn)
    assert not np.any(env.wrist_cloud().classes == 1)  # the box is out of view
    box = obs["points"][obs["points"][:, 3] == 1, :3]
    assert len(box) >= 896
    world = frames.to_world(box, *env.ee_pose())  # kept in the world, seen from the end-effector now
    lo, hi = load_object(BOX).visual.bounds + held_box.object_pos[0]
    assert np.all((world > lo - 0.003) & (world < hi + 0.003))


def test_sequential_ignores_actions_until_the_human_stops(sequential):
    env = sequential
    _, info = env.reset(seed=0, options={"scene": 0})
    stop = env.human_scene.stop_time
    ctrl = env.data.ctrl[env.panda.arm_actuators].copy()
    while not info["human_stopped"]:
        assert env.time < stop
        _, _, terminated, _, info = env.step(FORWARD)
        np.testing.assert_array_equal(env.data.ctrl[env.panda.arm_actuators], ctrl)
        np.testing.assert_allclose(env.data.qpos[env.panda.arm_qpos], HOME_JOINTS, atol=1e-4)
        assert not terminated
    assert env.time >= stop and env.robot_active
    before, _ = env.ee_pose()
    env.step(FORWARD)
    assert np.linalg.norm(env.ee_pose()[0] - before) > 0.02


def test_simultaneous_moves_from_the_start(synthetic):
    env = HandoverEnv(scenes=synthetic[:1], setting="simultaneous")
    env.reset(seed=0)
    before, _ = env.ee_pose()
    _, _, _, _, info = env.step(FORWARD)
    assert not info["human_stopped"] and np.linalg.norm(env.ee_pose()[0] - before) > 0.02


def test_a_reach_into_the_human_hand_fails_with_contact(home):
    tcp, axis = home
    env = HandoverEnv(scenes=[still(BOX, (0.61, 0.40, TABLE_TOP_Z), wrist=tcp + 0.2 * axis)])
    env.reset(seed=0)
    for _ in range(10):
        _, reward, terminated, truncated, info = env.step(FORWARD)
        if terminated:
            break
    assert terminated and not truncated and reward == 0.0
    assert info["status"] == "contact" and not info["released"] and env.touches().human
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(ZERO)


def test_the_grasp_phase_releases_the_object_and_succeeds(held_box):
    env = HandoverEnv(scenes=[held_box])
    env.reset(seed=0)
    target = f"{BOX}_target"
    tracker = [env.model.actuator(f"{target}_{a}").id for a in ("x", "y", "z", "xrot", "yrot", "zrot")]
    geoms = np.flatnonzero((env.model.geom_bodyid == env.object_body) & (env.model.geom_contype > 0))
    gains = env.model.actuator_gainprm[tracker, 0].copy()

    def bits():
        return [(int(env.model.geom_contype[g]), int(env.model.geom_conaffinity[g])) for g in geoms]

    assert np.all(gains > 0) and set(bits()) == {collision.HELD_OBJECT}
    obs, reward, terminated, truncated, info = grasp_and_retreat(env)
    assert terminated and not truncated and reward == 1.0
    assert info["status"] == "success" and info["is_success"] and info["released"]
    assert all(env.touches().fingers) and all(env.touches().pads)
    assert np.linalg.norm(env.ee_pose()[0] - GOAL_CENTER) < GOAL_RADIUS
    width = env.data.qpos[env.panda.finger_qpos].sum()
    assert 0.02 < width < 0.035  # closed on the 2.8 cm box
    # the sequence: 4 waypoints and the close (0.6 + 0.5 s), then retreat steps of 0.15 s
    assert info["time"] > 4 * 0.15 + CLOSE_TIME
    # released: the tracker has let go, the object collides with all but the replayed hand
    np.testing.assert_array_equal(env.model.actuator_gainprm[tracker, 0], 0.0)
    assert set(bits()) == {collision.OBJECT} and not collision.collides(collision.OBJECT, collision.REPLAYED_HAND)
    env.reset(seed=0)  # the next episode starts held again
    np.testing.assert_array_equal(env.model.actuator_gainprm[tracker, 0], gains)
    assert set(bits()) == {collision.HELD_OBJECT}


def test_letting_go_of_the_released_object_drops_it(held_box):
    env = HandoverEnv(scenes=[held_box])
    env.reset(seed=0)
    pos, quat = env.ee_pose()
    for p in pos + np.outer([0.25, 0.5, 0.75, 1.0], GRASP_STANDOFF * frames.matrix(quat)[:, 2]):
        assert not env.move_to(p, quat, closed=False, duration=0.15)
    assert not env.move_to(p, quat, closed=True, duration=CLOSE_TIME)
    assert env.released and env.status == "running"
    assert env.move_to(p, quat, closed=False, duration=1.0)  # open: it falls
    _, reward, terminated, _, info = env.transition()
    assert terminated and reward == 0.0 and info["status"] == "drop"
    assert env.object_pose()[0][2] < 1.3


def test_the_tracker_holds_against_40_n_and_yields_to_60(held_box):
    env = HandoverEnv(scenes=[held_box])
    for force, moved in ((40.0, False), (60.0, True)):
        env.reset(seed=0)
        start, _ = env.object_pose()
        env.data.xfrc_applied[env.object_body, 1] = force  # along the world y: one axis of the target frame
        env.step(ZERO)
        assert (np.linalg.norm(env.object_pose()[0] - start) > 0.05) == moved
        assert not env.released


def test_auto_grasp_runs_the_grasp_phase_when_the_predictor_fires(held_box):
    calls = []

    def predictor(obs):
        calls.append(obs["points"].shape)
        return 0.95 if len(calls) == 2 else 0.5

    env = HandoverEnv(scenes=[held_box], auto_grasp=True, grasp_predictor=predictor)
    env.reset(seed=0)
    _, reward, terminated, _, _ = env.step(ZERO)
    assert not terminated and calls == [(1024, 5)]
    _, reward, terminated, _, info = env.step(ZERO)  # fires: the whole grasp phase runs in this step
    assert terminated and reward == 1.0 and info["status"] == "success" and env.steps == 2 and len(calls) == 2


def test_timeout(sequential):
    env = HandoverEnv(scenes=sequential.scenes[:1], max_time=0.5)
    env.reset(seed=0)
    for k in range(4):
        _, reward, terminated, truncated, info = env.step(ZERO)
        assert terminated == (k == 3) and not truncated
    assert info["status"] == "timeout" and info["time"] == pytest.approx(0.5) and reward == 0.0
    assert inspect.signature(HandoverEnv).parameters["max_time"].default == 13.0


def test_ray_cast_and_rendered_clouds_agree(held_box, home):
    tcp, axis = home
    scene = still(BOX, held_box.object_pos[0], wrist=tcp + 0.3 * axis + (0.06, 0.0, 0.0))  # hand and box in view
    ray = HandoverEnv(scenes=[scene], camera_size=96)
    rendered = HandoverEnv(scenes=[scene], camera_size=96, pointcloud="rendered")
    ray.reset(seed=0)
    rendered.reset(seed=0)
    a, b = ray.wrist_cloud(), rendered.wrist_cloud()
    rendered.close()
    assert np.sum(a.classes == 1) > 100 and np.sum(a.classes == 2) > 30
    common, i, j = np.intersect1d(a.pixels, b.pixels, return_indices=True)
    assert len(common) >= 0.98 * len(np.union1d(a.pixels, b.pixels))
    same = a.geoms[i] == b.geoms[j]  # at a silhouette a tessellated capsule may cover a pixel the exact one misses
    assert same.mean() >= 0.99
    error = np.linalg.norm(a.points[i][same] - b.points[j][same], axis=1)
    assert np.percentile(error, 95) < 5e-4 and error.max() < 3e-3


def test_depth_noise_and_hand_mislabelling(held_box, home):
    tcp, axis = home
    scene = still(BOX, held_box.object_pos[0], wrist=tcp + 0.3 * axis + (0.06, 0.0, 0.0))
    clean, _ = HandoverEnv(scenes=[scene]).reset(seed=0)
    noisy, _ = HandoverEnv(scenes=[scene], depth_noise=1.0).reset(seed=0)
    assert clean["points"][:, 3:].sum(axis=0).tolist() == [896, 128]
    # every noisy point within millimetres of the clean cloud (the noise draws change which points are resampled)
    gap = np.linalg.norm(noisy["points"][:, None, :3] - clean["points"][None, :, :3], axis=2).min(axis=1)
    assert 1e-4 < np.median(gap) < 3e-3 and gap.max() < 0.02
    counts = [HandoverEnv(scenes=[scene], mislabel_parts=k).reset(seed=0)[0]["points"][:, 3:].sum(axis=0).tolist()
              for k in (3, 6)]
    assert counts[0] == [896, 128] and counts[1] == [1024, 0]  # all six parts labelled object: no hand left


def test_same_seed_same_episode(synthetic):
    def rollout(env, seed):
        obs, info = env.reset(seed=seed)
        arrays, infos = [obs["points"]], [info]
        for a in np.random.default_rng(0).uniform(-0.5, 0.5, (6, 6)).astype(np.float32):
            obs, reward, terminated, truncated, info = env.step(a)
            arrays += [obs["points"], obs["joints"], np.array([reward])]
            infos.append(info)
        return np.concatenate([x.ravel() for x in arrays]), infos

    env = HandoverEnv(scenes=synthetic, setting="simultaneous")
    a, infos_a = rollout(env, 3)
    b, infos_b = rollout(HandoverEnv(scenes=synthetic, setting="simultaneous"), 3)
    np.testing.assert_array_equal(a, b)
    assert infos_a == infos_b
    c, _ = rollout(env, 4)
    assert not np.array_equal(a, c)


def test_contact_free_steps_in_one_call_give_the_same_episodes(home, held_box, monkeypatch):
    # with the human still and nothing touching, MuJoCo takes the steps in one call (handover.CONTACT_FREE_BATCH);
    # a reach into the hand meets its contact inside such a call, the grasp phase its touches and release
    tcp, axis = home
    reach = still(BOX, (0.61, 0.40, TABLE_TOP_Z), wrist=tcp + 0.2 * axis)

    def episodes():
        arrays, infos = [], []
        env = HandoverEnv(scenes=[reach])
        env.reset(seed=0)
        for _ in range(10):
            obs, _, terminated, _, info = env.step(FORWARD)
            arrays += [env.data.qpos.copy(), obs["points"]]
            infos.append(info)
            if terminated:
                break
        env = HandoverEnv(scenes=[held_box])
        env.reset(seed=0)
        obs, _, _, _, info = grasp_and_retreat(env)
        return arrays + [env.data.qpos.copy(), obs["points"]], infos + [info]

    calls = []
    step = mujoco.mj_step
    monkeypatch.setattr(mujoco, "mj_step", lambda *args: calls.append(1) or step(*args))
    batched, batched_infos = episodes()
    batched_calls = len(calls)
    monkeypatch.setattr(handover, "CONTACT_FREE_BATCH", 1)
    calls.clear()
    single, single_infos = episodes()
    assert [i["status"] for i in batched_infos[-2:]] == ["contact", "success"]
    assert batched_infos == single_infos and batched_calls < 0.7 * len(calls)
    for a, b in zip(batched, single, strict=True):
        np.testing.assert_array_equal(a, b)


def test_pickling_keeps_the_settings(synthetic):
    env = HandoverEnv(scenes=synthetic, setting="simultaneous", depth_noise=0.5, camera_size=48)
    clone = pickle.loads(pickle.dumps(env))
    assert (clone.setting, clone.depth_noise, clone.camera_size, len(clone.scenes)) == ("simultaneous", 0.5, 48, 2)
    a, _ = env.reset(seed=5)
    b, _ = clone.reset(seed=5)
    np.testing.assert_array_equal(a["points"], b["points"])


def test_check_env_passes_without_warnings(synthetic):
    env = gym.make("HOI/Handover-v0", scenes=synthetic)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped.metadata["render_fps"] == round(1 / env.unwrapped.dt) == 7
    assert env.spec.max_episode_steps is None  # the env ends its episodes itself


def test_torchrl_gym_wrapper_specs(synthetic):
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv("HOI/Handover-v0", scenes=synthetic[:1], setting="simultaneous")
    check_env_specs(env)
    env.close()


def test_stable_baselines3_on_the_dict_space(synthetic):
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = HandoverEnv(scenes=synthetic[:1], setting="simultaneous")
    with pytest.warns(UserWarning, match="points has an unconventional shape"):  # its only remark: (1024, 5) is 2-D
        sb3_check_env(env)
    model = sb3.PPO("MultiInputPolicy", env, n_steps=8, batch_size=8, n_epochs=1, device="cpu", seed=0)
    model.learn(8)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.shape == (6,)


def test_scene_files_and_bad_input(synthetic, tmp_path):
    save_scene(tmp_path / "can.npz", synthetic[0])
    env = HandoverEnv(scenes=[tmp_path / "can.npz"])
    assert env.scenes[0].object_name == synthetic[0].object_name
    for kwargs, error, match in [
        ({"setting": "sequentially"}, ValueError, r"setting must be one of \('sequential', 'simultaneous'\)"),
        ({"scenes": []}, ValueError, "scenes is empty"),
        ({"scenes": synthetic[0]}, TypeError, "scenes must be a list"),
        ({"scenes": [tmp_path / "missing.npz"]}, FileNotFoundError, "missing.npz"),
        ({"split": "s9"}, ValueError, "split must be one of"),
        ({"auto_grasp": True}, ValueError, "auto_grasp=True needs a grasp_predictor"),
        ({"grasp_predictor": 0.9}, TypeError, "grasp_predictor must be a callable"),
        ({"mislabel_parts": 7}, ValueError, r"mislabel_parts must be in \[0, 6\]"),
        ({"depth_noise": -1.0}, ValueError, "depth_noise must be >= 0"),
        ({"pointcloud": "lidar"}, ValueError, "pointcloud must be one of"),
        ({"render_view": "top"}, ValueError, "render_view must be one of"),
        ({"max_time": 0}, ValueError, "max_time must be > 0"),
    ]:
        with pytest.raises(error, match=match):
            HandoverEnv(**{"scenes": synthetic[:1], **kwargs})
    env.reset(seed=0)
    for options, error, match in [({"scene": 5}, ValueError, r"options\['scene'\]: index 5 out of range"),
                                  ({"scene": "can"}, TypeError, "a HandoverScene or an integer index"),
                                  ({"object": "x"}, ValueError, "unknown keys")]:
        with pytest.raises(error, match=match):
            env.reset(options=options)
    for action, match in [(np.zeros(7), r"expected shape \(6,\)"), (np.full(6, np.nan), "non-finite")]:
        with pytest.raises(ValueError, match=match):
            env.step(action)
    with pytest.raises(RuntimeError, match="once the human has stopped"):
        env.move_to(*env.ee_pose(), closed=False, duration=0.15)


def test_a_blow_up_truncates_the_episode(synthetic):
    env = HandoverEnv(scenes=synthetic[:1], setting="simultaneous")
    _, info = env.reset(seed=0)
    env.data.qvel[env.panda.arm_dof] = 1e12
    _, reward, terminated, truncated, blown = env.step(ZERO)
    assert truncated and not terminated and reward == 0.0 and blown["sim_unstable"]
    assert set(blown) == set(info)
    with pytest.raises(RuntimeError, match="blew up"):
        env.step(ZERO)
    _, info = env.reset(seed=0)
    assert not info["sim_unstable"]


def test_rendering_the_scene_the_wrist_camera_and_the_points(synthetic, tmp_path):
    scene = HandoverEnv(scenes=synthetic[:1], render_mode="rgb_array", width=160, height=120)
    wrist = HandoverEnv(scenes=synthetic[:1], render_mode="rgb_array", render_view="wrist", width=160, height=120)
    obs, _ = scene.reset(seed=0)
    wrist.reset(seed=0)
    a, b = scene.render(), wrist.render()
    assert a.shape == b.shape == (120, 160, 3) and a.dtype == np.uint8
    assert a.std() > 10 and b.std() > 10 and not np.array_equal(a, b)
    picture = render_points(obs["points"], tmp_path / "points.png", size=128)
    from PIL import Image

    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "points.png")), picture)
    colours = {tuple(c) for c in picture.reshape(-1, 3)}
    assert (245, 140, 30) in colours  # object points drawn
    blank = render_points(np.zeros((10, 5), np.float32), size=16)  # rows without a class: nothing drawn
    assert len(np.unique(blank.reshape(-1, 3), axis=0)) == 1
    scene.close()
    wrist.close()
