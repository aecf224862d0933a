"""Bad input to the environments: kwargs at construction, reset options, episode ends.

Every check runs before any physics: a failing construction or reset raises ValueError / TypeError
naming the argument (and leaves the env as it was)."""

import gymnasium as gym
import numpy as np
import pytest

import hoi_gym  # noqa: F401  (registers the ids)
from hoi_gym.envs import DGraspEnv, DGraspMotionEnv
from hoi_gym.envs.dgrasp import EPISODE_STEPS, DGraspConfig
from hoi_gym.grasps import load_reference_set
from hoi_gym.objects import load_object
from hoi_gym.tasks.dgrasp import RewardWeights

ZERO = np.zeros(51, np.float32)


@pytest.fixture(scope="module")
def refs():
    return load_reference_set("ycb", "right", "train")


@pytest.fixture(scope="module")
def env():
    env = DGraspEnv()
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"frame_skip": 0}, ValueError, "frame_skip must be an integer >= 1"),  # was ZeroDivisionError
    ({"frame_skip": -1}, ValueError, "frame_skip"),  # was a frozen simulation
    ({"frame_skip": 2.5}, TypeError, "frame_skip must be an integer"),
    ({"start_distance": -0.1}, ValueError, "start_distance must be >= 0"),
    ({"start_distance": np.inf}, ValueError, "start_distance must be a finite number"),
    ({"reset_noise_pos": -0.01}, ValueError, "reset_noise_pos must be >= 0"),
    ({"reset_noise_rot": np.nan}, ValueError, "reset_noise_rot must be a finite number"),
    ({"width": 0}, ValueError, "width must be an integer >= 1"),
    ({"height": -360}, ValueError, "height must be an integer >= 1"),
    ({"width": 4000}, ValueError, r"width must be <= 1280 \(the scene's offscreen buffer\)"),
    ({"height": "360"}, TypeError, "height must be an integer"),
    ({"references": ["ycb/025_mug"]}, TypeError, r"references\[0\] must be a GraspReference, got str"),
    ({"references": []}, ValueError, "references is empty"),
    ({"side": "middle"}, ValueError, r"side must be one of \('right', 'left'\)"),
    ({"features": "pixels"}, ValueError, "features must be one of"),
    ({"goal_space": "false"}, TypeError, "goal_space must be True or False"),
    ({"contact_reward": None}, TypeError, "contact_reward must be True or False"),
    ({"wrist_guidance": 1}, TypeError, "wrist_guidance must be True or False"),
    ({"reward_weights": {"position": 2.0}}, TypeError, "reward_weights must be a hoi_gym.tasks.dgrasp.RewardWeights"),
    ({"reward_weights": RewardWeights(pose=-0.1)}, ValueError, "reward_weights.pose must be >= 0"),
    ({"label_start_prob": 1.5}, ValueError, r"label_start_prob must be in \[0.0, 1.0\]"),
    ({"action_bound": 0.0}, ValueError, "action_bound must be > 0"),
    ({"action_bound": True}, TypeError, "action_bound must be a number"),
    ({"episode_steps": 0}, ValueError, "episode_steps must be an integer >= 1"),
    ({"split": "val"}, ValueError, "unknown split 'val'"),
    ({"grasp_steps": 10}, TypeError, r"DGraspEnv.__init__\(\) got an unexpected keyword argument 'grasp_steps'"),
    ({"frameskip": 2}, TypeError, r"unexpected keyword argument 'frameskip' \(did you mean 'frame_skip'\?\)"),
])
def test_dgrasp_kwargs_are_checked_at_construction(kwargs, error, match):
    with pytest.raises(error, match=match):
        DGraspEnv(**kwargs)


@pytest.mark.parametrize(("field", "value", "error", "match"), [
    ("side", "middle", ValueError, r"side must be one of \('right', 'left'\), got 'middle'"),
    ("start_pose", "label", ValueError, r"start_pose must be one of \('pregrasp', 'open'\)"),
    ("object_inertia", "heavy", ValueError, r"object_inertia must be one of \('real', 'unit'\)"),
    ("frame_skip", 0, ValueError, "frame_skip must be an integer >= 1, got 0"),
    ("reset_lift", -0.01, ValueError, "reset_lift must be >= 0"),
    ("contact_reward", "no", TypeError, "contact_reward must be True or False"),
    ("reward_weights", RewardWeights(impulse=-2.0), ValueError, "reward_weights.impulse must be >= 0"),
    ("episode_steps", 0, ValueError, "episode_steps must be an integer >= 1"),
    ("grasp_steps", 1.5, TypeError, "grasp_steps must be an integer"),
    ("window_s", -1.0, ValueError, "window_s must be > 0"),
    ("goal_range", "far", ValueError, "goal_range must be one of"),
])
def test_config_validation_names_the_field(field, value, error, match):
    bad = DGraspConfig(**{field: value})
    with pytest.raises(error, match=match):
        bad.validate()
    flag = "--env." + match.replace("_", "-")  # spelled as the caller names its fields (the CLI: flags)
    with pytest.raises(error, match=flag):
        bad.validate(spell=lambda name: "--env." + name.replace("_", "-"))
    assert DGraspConfig(episode_steps=None).validate() is None  # None: no limit of the env's own


def test_the_envs_check_their_kwargs_once_through_the_config(monkeypatch):
    checked = []
    validate = DGraspConfig.validate
    monkeypatch.setattr(DGraspConfig, "validate", lambda self, spell=str: (checked.append(self), validate(self, spell))[1])
    DGraspMotionEnv(grasp_steps=3, side="right")
    assert checked == [DGraspConfig(grasp_steps=3)]
    with pytest.raises(ValueError, match=r"flat=True has no motion synthesis phase .*\(static_grasp=True\)"):
        DGraspMotionEnv(flat=True, static_grasp=True)


def test_a_single_reference_must_be_wrapped_in_a_list(refs):
    with pytest.raises(TypeError, match=r"wrap a single one in a list"):
        DGraspEnv(references=refs[0])
    env = DGraspEnv(references=(refs[0],), frame_skip=np.int64(13), start_distance=np.float32(0.1))
    assert env.references == [refs[0]] and env.frame_skip == 13  # numpy numbers and tuples are fine


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"grasp_steps": -1}, ValueError, "grasp_steps must be an integer >= 0"),  # was: no motion phase ever
    ({"grasp_steps": 60.0}, TypeError, "grasp_steps must be an integer"),
    ({"window_s": 0.0}, ValueError, "window_s must be > 0"),
    ({"motion_wrist_kp": -500.0}, ValueError, "motion_wrist_kp must be > 0"),
    ({"goal_range": "medium"}, ValueError, r"goal_range must be one of \('easy', 'hard', 'hold'\)"),
    ({"flat": "yes"}, TypeError, "flat must be True or False"),
    ({"static_grasp": 0}, TypeError, "static_grasp must be True or False"),
    ({"episode_steps": 100}, TypeError, "unexpected keyword argument 'episode_steps'"),  # its episodes: grasp + window
    ({"frame_skip": 0}, ValueError, "frame_skip"),  # DGraspEnv's checks apply
])
def test_motion_kwargs_are_checked_at_construction(kwargs, error, match):
    with pytest.raises(error, match=match):
        DGraspMotionEnv(**kwargs)


@pytest.mark.parametrize(("options", "error", "match"), [
    # was: the typo ignored and a random object used
    ({"Object": "ycb/025_mug"}, ValueError,
     r"unknown keys \['Object'\]; allowed: \['hold_pose', 'object', 'reference', 'start_qpos'\] \(did you mean 'object'\?\)"),
    ({"goal": (np.zeros(3), np.array([1.0, 0, 0, 0]))}, ValueError, r"unknown keys \['goal'\]"),  # DGraspMotion's
    ([("object", "ycb/025_mug")], TypeError, "options must be a dict"),
    ({"reference": True}, TypeError, "a bool is not an index"),  # was: reference 1
    ({"reference": 10**6}, ValueError, r"index 1000000 out of range \[0, \d+\)"),
    ({"reference": -1}, ValueError, "out of range"),
    ({"reference": "0"}, TypeError, "must be a GraspReference or an integer index"),
    ({"object": 25}, TypeError, "options\\['object'\\] must be an object name"),
    ({"start_qpos": np.full(51, np.nan)}, ValueError, r"options\['start_qpos'\] contains NaN or inf"),  # was NaN obs
    ({"start_qpos": np.zeros(50)}, ValueError, r"options\['start_qpos'\]: expected shape \(51,\), got \(50,\)"),
    ({"start_qpos": "open"}, TypeError, r"options\['start_qpos'\] must be an array of numbers"),
    ({"hold_pose": np.full(51, np.inf)}, ValueError, r"options\['hold_pose'\] contains NaN or inf"),
])
def test_bad_reset_options_raise_before_anything_changes(env, options, error, match):
    before = env.reference, env.data.qpos.copy()
    with pytest.raises(error, match=match):
        env.reset(options=options)
    assert env.reference is before[0]
    np.testing.assert_array_equal(env.data.qpos, before[1])


def test_integer_references_still_index_and_bools_do_not(env):
    env.reset(seed=0, options={"reference": np.int64(1)})
    assert env.reference is env.references[1]
    env.reset(seed=0, options={"reference": 0, "object": env.references[0].object_name})
    assert env.reference is env.references[0]


def test_an_object_asset_needs_a_sensible_friction(env):
    with pytest.raises(ValueError, match=r"options\['object'\].friction must be >= 0, got -1.0"):
        env.reset(options={"object": load_object("ycb/025_mug", friction=-1.0)})  # was: simulated with it


@pytest.fixture(scope="module")
def motion():
    env = DGraspMotionEnv(grasp_steps=1, window_s=0.05)  # 1 grasp step + 2 window steps
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(("quat", "match"), [
    (np.zeros(4), "the zero quaternion is no rotation"),  # was a NaN goal
    (np.array([np.nan, 0.0, 0.0, 0.0]), "contains NaN or inf"),
    (np.array([2.0, 0.0, 0.0, 0.0]), "expected a unit quaternion .* got norm 2; normalize it"),
    (np.array([1.0, 0.0, 0.0]), r"expected shape \(4,\)"),
])
def test_goal_quaternions_must_be_unit(motion, quat, match):
    with pytest.raises(ValueError, match=match):
        motion.reset(options={"goal": (np.zeros(3), quat)})


def test_goal_option_shape_and_nearly_unit_quaternions(motion):
    for goal, match in [(np.zeros(7), "expected a pair"), ((np.full(3, np.inf), np.array([1.0, 0, 0, 0])),
                                                           r"options\['goal'\] position contains NaN or inf"),
                        ({"gaol": 1}, None)]:
        with pytest.raises(ValueError, match=match or r"unknown keys \['gaol'\].*did you mean 'goal'"):
            motion.reset(options=goal if match is None else {"goal": goal})
    nearly = np.array([1.0, 1e-4, 0.0, 0.0]) * 1.0005  # rounding, e.g. through float32: normalized
    motion.reset(options={"goal": (np.zeros(3), nearly)})
    np.testing.assert_allclose(motion.goal_quat, nearly / np.linalg.norm(nearly), rtol=0, atol=1e-15)


def test_a_direct_dgrasp_env_truncates_at_its_episode_length():
    assert DGraspEnv().episode_steps == EPISODE_STEPS == gym.spec("HOI/DGrasp-v0").max_episode_steps
    made = gym.make("HOI/DGrasp-v0")
    assert made.unwrapped.episode_steps is None  # the id's TimeLimit ends its episodes (also a longer one)
    env = DGraspEnv(episode_steps=3)
    env.reset(seed=0)
    truncated = [env.step(ZERO)[3] for _ in range(3)]
    assert truncated == [False, False, True]
    env.reset(seed=1)
    assert not env.step(ZERO)[3]  # reset starts the count again


def test_the_motion_env_ends_its_episodes_registered_and_direct(motion):
    assert gym.spec("HOI/DGraspMotion-v0").max_episode_steps == DGraspMotionEnv().max_steps == 234
    motion.reset(seed=0)
    assert motion.max_steps == motion.episode_steps == 3
    steps = [motion.step(ZERO) for _ in range(3)]
    assert [s[3] for s in steps] == [False, False, True] and not any(s[2] for s in steps)
    assert {"success", "sim_dist", "mpe", "geodesic"} <= set(steps[-1][4])
