"""HOI/DGrasp-v0: API conformance, determinism, options, ablations, bad input, blow-ups."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hoi_gym  # noqa: F401  (registers the ids)
from hoi_gym.envs import DGraspEnv, DGraspMotionEnv
from hoi_gym.envs.dgrasp import GRASP_STEPS, DGraspConfig
from hoi_gym.grasps import load_reference_set, pregrasp
from hoi_gym.synthesis import ShortfallWarning
from hoi_gym.hand import joint_limits, open_pose
from hoi_gym.objects.unseen import unseen_objects
from hoi_gym.tasks import dgrasp as task


@pytest.fixture(scope="module")
def refs():
    return load_reference_set("ycb", "right", "train")


def test_check_env_passes_without_warnings():
    env = gym.make("HOI/DGrasp-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == 195
    assert env.unwrapped.metadata["render_fps"] == round(1 / env.unwrapped.dt)
    assert env.observation_space.shape == (279,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (51,) and np.all(env.action_space.high == 1.0)
    for attr in ("model", "data", "frame_skip"):
        assert hasattr(env.unwrapped, attr)


def rollout(env, seed, steps=25, action_seed=0):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    out = [obs]
    rewards = []
    for _ in range(steps):
        obs, r, *_ = env.step(rng.uniform(-1, 1, 51).astype(np.float32))
        out.append(obs)
        rewards.append(r)
    return np.array(out), np.array(rewards)


def test_same_seed_same_episode():
    env = DGraspEnv()
    a = rollout(env, 7)
    b = rollout(DGraspEnv(), 7)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    c = rollout(env, 8)
    assert not np.array_equal(a[0][0], c[0][0])


def test_an_env_from_its_config_is_the_env_from_kwargs(refs):
    """DGraspEnv.from_config / config_kwargs (what gym.make gets) and the same kwargs written out
    make the same env: same config, same first observation and steps for a seed."""
    cfg = DGraspConfig(features="raw", goal_space=False, start_pose="open", frame_skip=10,
                       reward_weights=task.RewardWeights(position=3.0), grasp_steps=4, goal_range="hard")
    grasp_kwargs = dict(features="raw", goal_space=False, start_pose="open", frame_skip=10,
                        reward_weights=task.RewardWeights(position=3.0))
    for cls, kwargs, config in ((DGraspEnv, grasp_kwargs, DGraspConfig(**grasp_kwargs)),
                                (DGraspMotionEnv, {**grasp_kwargs, "grasp_steps": 4, "goal_range": "hard"}, cfg)):
        by_kwargs = cls(references=refs[:3], **kwargs)
        by_config = cls.from_config(cfg, references=refs[:3])
        assert by_kwargs.config == by_config.config == config  # the grasp env keeps the motion defaults
        a, b = rollout(by_kwargs, 5, steps=6), rollout(by_config, 5, steps=6)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
    made = gym.make("HOI/DGrasp-v0", references=refs[:3], **DGraspEnv.config_kwargs(cfg))
    np.testing.assert_array_equal(made.reset(seed=5)[0], rollout(DGraspEnv(references=refs[:3], **grasp_kwargs), 5)[0][0])
    assert made.unwrapped.episode_steps == 195 and DGraspConfig().grasp_steps == GRASP_STEPS


def test_per_step_state_equals_the_checked_one():
    """The env builds its DGraspState unchecked every step; the checked constructor agrees with it
    (the rotation matrices from MuJoCo's xmat included)."""
    env = DGraspEnv()
    env.reset(seed=3)
    for _ in range(20):
        env.step(np.random.default_rng(0).uniform(-1, 1, 51).astype(np.float32))
    state = env.state()
    checked = task.DGraspState(**{f: getattr(state, f) for f in task.DGraspState.__dataclass_fields__
                                  if f not in ("wrist_rot", "object_rot")})
    for name in task.DGraspState.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(state, name), getattr(checked, name), err_msg=name)


def test_info_has_the_same_keys_every_step_and_rewards_add_up():
    env = DGraspEnv()
    _, info0 = env.reset(seed=0)
    for _ in range(5):
        _, r, terminated, truncated, info = env.step(env.action_space.sample())
        assert info.keys() == info0.keys()
        assert r == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")))
        assert not terminated and not truncated and not info["sim_unstable"]
    assert info["phase"] == "grasp" and isinstance(info["is_success"], bool)


def test_plain_resets_simulate_the_reference_object():
    env = DGraspEnv()
    names = set()
    for seed in range(8):
        env.reset(seed=seed)
        assert env.asset.name == env.reference.object_name == env.scene.model.body(env.object_body).name
        names.add(env.asset.name)
    assert len(names) > 1


def test_hold_pose_fixes_the_pd_targets(refs):
    env = DGraspEnv()
    ref = refs[5]
    env.reset(seed=0, options={"reference": ref, "start_qpos": ref.qpos, "hold_pose": ref.qpos})
    env.step(np.ones(51, np.float32))
    np.testing.assert_allclose(env.data.ctrl[env.scene.hands["right"].actuators], ref.qpos, atol=1e-12)
    env.reset(seed=0)
    env.step(np.ones(51, np.float32))
    assert not np.allclose(env.data.ctrl[env.scene.hands["right"].actuators], ref.qpos)


def test_options_choose_object_and_reference(refs):
    env = DGraspEnv()
    obs, info = env.reset(seed=0, options={"object": "ycb/025_mug"})
    assert info["object_name"] == "ycb/025_mug" and env.reference.object_name == "ycb/025_mug"
    ref = refs[30]
    env.reset(seed=0, options={"reference": ref})
    assert env.reference is ref
    env.reset(seed=0, options={"reference": 30})
    assert env.reference is env.references[30]
    start = ref.qpos.copy()
    env.reset(options={"reference": ref, "start_qpos": start})
    np.testing.assert_allclose(env.data.qpos[env.scene.hands["right"].qpos], start)


def test_an_object_the_generator_finds_no_grasp_on_raises_saying_so(refs):
    """A 1 cm cube on the table: the generator's ShortfallWarning says why, the reset says what to do."""
    env = DGraspEnv(references=refs[:1])
    with (pytest.warns(ShortfallWarning, match="0 of 1 references on 'mesh/cube_1cm'"),
          pytest.raises(RuntimeError, match=r"no grasp reference on 'mesh/cube_1cm'.*GeneratorConfig\(table=False\)")):
        env.reset(seed=0, options={"object": unseen_objects(names=["cube_1cm"])[0]})


def test_label_start_curriculum(refs):
    """label_start_prob: that fraction of plain resets starts exactly at the label; 0 leaves the
    reference's start (and its random stream) untouched."""
    hand = lambda env: env.data.qpos[env.scene.hands["right"].qpos].copy()
    always, never, half = (DGraspEnv(references=refs[:40], label_start_prob=p) for p in (1.0, 0.0, 0.5))
    for seed in range(3):
        always.reset(seed=seed)
        np.testing.assert_array_equal(hand(always), always.reference.qpos)
        never.reset(seed=seed)
        assert np.abs(hand(never) - never.reference.qpos).max() > 0.01  # the reference's pre-grasp start
        default = DGraspEnv(references=refs[:40])
        default.reset(seed=seed)
        np.testing.assert_array_equal(hand(default), hand(never))
    at_label = []
    for seed in range(40):
        half.reset(seed=seed)
        at_label.append(np.array_equal(hand(half), half.reference.qpos))
    assert 10 <= sum(at_label) <= 30
    with pytest.raises(ValueError, match="label_start_prob"):
        DGraspEnv(label_start_prob=1.5)


def test_action_bound_widens_the_residual(refs):
    """action_bound b: the action space is [-b, b]^51 and a residual of a reaches a · scale (the
    default b = 1 stops at one scale unit); the motion env reads its finger residuals the same way."""
    wide = DGraspEnv(references=refs[:4], action_bound=20.0)
    assert np.all(wide.action_space.high == 20.0) and np.all(wide.action_space.low == -20.0)
    narrow = DGraspEnv(references=refs[:4])
    a = np.zeros(51, np.float32)
    a[6:] = 10.0
    lower, upper = joint_limits("right")[6:].T

    def finger_targets(env) -> tuple[np.ndarray, np.ndarray]:
        """The finger PD targets a step with action ``a`` sets, and the joints they start from."""
        q = env.hand_qpos()
        env.step(a)
        return env.data.ctrl[env.hand.actuators[6:]], q

    for env, reach in ((wide, 10.0), (narrow, 1.0)):
        env.reset(seed=0, options={"reference": 0})
        targets, q = finger_targets(env)
        np.testing.assert_allclose(targets, np.clip(q[6:] + reach * task.ACTION_SCALE[6:], lower, upper), atol=1e-12)
    motion = DGraspMotionEnv(references=refs[:4], action_bound=20.0, grasp_steps=1)
    motion.reset(seed=0, options={"reference": 0})
    motion.step(np.zeros(51, np.float32))  # now in the motion phase
    targets, q = finger_targets(motion)
    np.testing.assert_allclose(targets, np.clip(q[6:] + 10.0 * task.ACTION_SCALE[6:], lower, upper), atol=1e-12)
    for bad in (0.0, -1.0, np.inf):
        with pytest.raises(ValueError, match="action_bound"):
            DGraspEnv(references=refs[:4], action_bound=bad)


def test_wrist_guidance_brings_the_wrist_to_the_label(refs):
    ref = refs[0]
    env = DGraspEnv(start_pose="open")  # the open hand 10 cm back: guidance alone, no finger in the way
    env.reset(seed=0, options={"reference": ref})
    palm = env.scene.hands["right"].palm_body
    before = np.linalg.norm(env.data.xpos[palm] - ref.wrist_pos)
    for _ in range(60):
        env.step(np.zeros(51, np.float32))
    after = np.linalg.norm(env.data.xpos[palm] - ref.wrist_pos)
    assert before > 0.05 and after < 0.3 * before
    unguided = DGraspEnv(wrist_guidance=False, start_pose="open")
    unguided.reset(seed=0, options={"reference": ref})
    for _ in range(60):
        unguided.step(np.zeros(51, np.float32))
    assert np.linalg.norm(unguided.data.xpos[palm] - ref.wrist_pos) > 0.8 * before


def test_ablations_change_observation_and_reward(refs):
    raw = DGraspEnv(features="raw")
    obs, _ = raw.reset(seed=0)
    assert obs.shape == (task.RAW_DIM,) and raw.observation_space.shape == (task.RAW_DIM,)
    no_goal = DGraspEnv(goal_space=False)
    obs, _ = no_goal.reset(seed=0)
    full, _ = DGraspEnv().reset(seed=0)
    goals = np.zeros(task.FEATURE_DIM, bool)
    for block in ("keypoint_goal", "pose_goal", "target_contacts", "matched_contacts"):
        goals[task.FEATURE_LAYOUT[block]] = True
    assert not obs[goals].any() and full[goals].any()
    np.testing.assert_array_equal(obs[~goals], full[~goals])  # only the goal space is gone
    no_contact = DGraspEnv(contact_reward=False)
    no_contact.reset(seed=0)
    _, _, _, _, info = no_contact.step(np.zeros(51, np.float32))
    assert info["reward_contact"] == 0.0 and info["reward_impulse"] == 0.0


def test_bad_input_raises_clear_errors(refs):
    env = DGraspEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(50))
    bad = np.zeros(51)
    bad[3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        env.step(bad)
    left = load_reference_set("ycb", "left", "train")[0]
    with pytest.raises(ValueError, match="left hand"):
        env.reset(options={"reference": left})
    with pytest.raises(ValueError, match="not for the chosen object"):
        env.reset(options={"reference": refs[0], "object": "ycb/025_mug"})
    with pytest.raises(ValueError, match="out of range"):
        env.reset(options={"reference": 10**6})
    with pytest.raises(ValueError, match="features"):
        DGraspEnv(features="pixels")


def test_blow_up_truncates_and_reset_recovers():
    env = DGraspEnv()
    env.reset(seed=0)
    env.data.qvel[:] = 1e12
    _, reward, terminated, truncated, info = env.step(np.zeros(51, np.float32))
    assert truncated and not terminated and info["sim_unstable"] and reward == 0.0
    obs, info = env.reset(seed=1)
    assert np.all(np.isfinite(obs)) and not info["sim_unstable"]
    _, _, _, truncated, info = env.step(np.zeros(51, np.float32))
    assert not truncated and not info["sim_unstable"]


@pytest.mark.parametrize("armature", [None, 0.0])
def test_wrist_at_the_euler_singularity_stays_stable(refs, armature):
    """Wrist y within 0.05 rad of ±pi/2 aligns the x and z hinges; random actions must not blow the
    wrist up. With the armature removed (0.0) the same episodes do blow up: the test can fail."""
    env = DGraspEnv(references=refs[:12])
    rng = np.random.default_rng(0)
    blown = 0
    for i, ref in enumerate(refs[:12]):
        q = ref.qpos.copy()
        q[4] = (-1) ** i * (np.pi / 2 - rng.uniform(0.0, 0.05))
        q[2] += 0.3  # clear of the object and the table
        env.reset(seed=i, options={"reference": ref, "start_qpos": q})
        if armature is not None:
            env.model.dof_armature[env.hand.dof[3:6]] = armature
        for _ in range(100):
            truncated, info = env.step(rng.uniform(-1, 1, 51).astype(np.float32))[3:]
            if truncated:
                blown += info["sim_unstable"]
                break
    assert (blown == 0) if armature is None else (blown > 0)


def test_mujoco_fatal_error_truncates_like_a_blow_up(monkeypatch):
    import mujoco

    env = DGraspEnv()
    env.reset(seed=0)

    def fail(*args):
        raise mujoco.FatalError("FactorizeHessian: rank-deficient sparse Hessian")

    monkeypatch.setattr(mujoco, "mj_step", fail)
    _, reward, terminated, truncated, info = env.step(np.zeros(51, np.float32))
    assert truncated and not terminated and info["sim_unstable"] and reward == 0.0
    monkeypatch.undo()
    obs, info = env.reset(seed=1)
    assert np.all(np.isfinite(obs)) and not info["sim_unstable"]


def test_human_render_mode_needs_a_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(ValueError, match="needs a display"):
        DGraspEnv(render_mode="human")


def test_human_render_mode_drives_the_passive_viewer(monkeypatch):
    """With a display, 'human' opens MuJoCo's passive viewer once and syncs it on reset and every
    step (the viewer itself is replaced here: this machine has no screen)."""
    import mujoco.viewer

    calls = {"launch": 0, "sync": 0, "close": 0}

    class FakeViewer:
        cam = mujoco.MjvCamera()

        def sync(self):
            calls["sync"] += 1

        def close(self):
            calls["close"] += 1

    def launch(model, data, **kwargs):
        calls["launch"] += 1
        return FakeViewer()

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch)
    env = DGraspEnv(render_mode="human", references=load_reference_set("ycb", "right", "test")[:1])
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(51, np.float32))
    assert env.render() is None
    env.close()
    assert calls == {"launch": 1, "sync": 5, "close": 1}


def test_env_pickles_and_renders():
    env = DGraspEnv(render_mode="rgb_array", width=160, height=120)
    clone = pickle.loads(pickle.dumps(env))
    a, _ = env.reset(seed=3)
    b, _ = clone.reset(seed=3)
    np.testing.assert_array_equal(a, b)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.std() > 5
    env.close()


def test_torchrl_gym_wrapper_specs():
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv("HOI/DGrasp-v0")
    check_env_specs(env)
    env.close()


def test_start_pose_pregrasp_with_the_reference_noise_or_the_open_hand():
    ref = load_reference_set("ycb", "right", "train")[0]
    env = DGraspEnv(references=[ref])
    env.reset(seed=3)
    q = env.hand_qpos()
    delta = q - ref.start_qpos
    assert np.all(np.abs(delta[:2]) <= 0.02) and delta[2] == pytest.approx(0.01)  # x, y noise; z +1 cm
    assert np.all(np.abs(delta[3:]) <= 0.05 + 1e-12) and np.abs(delta[6:]).max() > 0.01  # fingers too
    bare = ref.replace(start_qpos=None)  # no start of its own: the reference's median pre-grasp
    env.reset(seed=3, options={"reference": bare})
    median = pregrasp.median_pregrasp(ref.qpos, ref.wrist_quat)
    assert np.abs(env.hand_qpos()[6:] - median[6:]).max() <= 0.05 + 1e-12
    opened = DGraspEnv(references=[ref], start_pose="open", reset_noise_pos=0.0, reset_noise_rot=0.0)
    opened.reset(seed=3)
    q = opened.hand_qpos()
    np.testing.assert_allclose(q[6:], open_pose())
    assert np.linalg.norm(q[:3] - ref.qpos[:3]) == pytest.approx(opened.start_distance)
    with pytest.raises(ValueError, match="start_pose"):
        DGraspEnv(references=[ref], start_pose="label")
