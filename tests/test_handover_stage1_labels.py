"""Stage 1's labels (hoi_agents.handover_stage1): only a step on which the expert has a plan is
labelled. An expert with no feasible grasp stands still with a zero action; labelled, a quarter of
the s0 train episodes taught the BC actor to stand still (results/NOTES.md)."""

from __future__ import annotations

import numpy as np
import pytest
from test_agents_td3bc import TINY_NET

from hoi_agents.handover_config import HandoverTask, Stage1Params
from hoi_agents.handover_models import make_actor
from hoi_agents.handover_policy import ActorPolicy
from hoi_agents.handover_stage1 import Stage1Collector
from hoi_agents.td3bc_loss import EXPERT_ACTION, EXPERT_MASK, GOAL_MASK
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.experts import ExpertConfig, HandoverExpert

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py

NO_GRASP = ExpertConfig(min_alignment=1.0)  # no sampled grasp is aligned that well: the expert never plans


@pytest.fixture(scope="module")
def env():
    env = HandoverEnv(**HandoverTask(subset="test", scenes=(2,)).env_kwargs())  # a scene the expert hands over
    yield env
    env.close()


def collect(env, expert: HandoverExpert, **params) -> tuple:
    params = Stage1Params(**{"max_steps": 8, "random_start": 0.0, **params})
    policy = ActorPolicy(make_actor(False, TINY_NET), TINY_NET.points, expert=expert)
    return Stage1Collector(env, policy, params, 0.1).episode(np.random.default_rng(0))


def test_an_expert_episode_is_labelled_on_every_step_with_its_plan(env):
    data, summary = collect(env, HandoverExpert(), explore_ratio=0.0)
    assert not summary["rl"] and summary["steps"] > 1
    assert summary["labels"] == summary["steps"] and data[GOAL_MASK].all()
    moving = data[EXPERT_ACTION][:-1].abs().amax(-1)
    assert (moving > 0).all()  # zero only where it asks for the grasp, the last step


def test_an_expert_episode_without_a_plan_ends_unlabelled(env):
    data, summary = collect(env, HandoverExpert(NO_GRASP), explore_ratio=0.0)
    assert (summary["steps"], summary["labels"]) == (1, 0)
    assert bool(data["next", "truncated"][-1]) and not bool(data["next", "terminated"][-1])
    assert not data[EXPERT_MASK].any() and not data[GOAL_MASK].any()


def test_rl_episodes_get_no_label_without_a_plan_not_even_from_dagger(env):
    expert = HandoverExpert(NO_GRASP)
    data, summary = collect(env, expert, explore_ratio=1.0, expert_steps_min=2, expert_steps_max=2,
                            dagger_after=0, dagger_before=8, dagger_p=1.0)
    assert summary["rl"] and summary["steps"] == 8 and summary["labels"] == 0  # the actor drives on
    assert expert.label(env) is None


def test_dagger_labels_steer_towards_the_experts_own_grasp(env):
    """Where the expert drove, its label is its own action; where the actor drives (and here barely
    moves), the labels keep steering towards the grasp the expert chose, which it keeps."""
    expert = HandoverExpert()
    env.reset(seed=0, options={"scene": 0, "static_human": True})
    expert.reset(env)
    obs = None
    for _ in range(2):  # the expert drives two steps
        action, _ = expert.act(obs, env)
        np.testing.assert_array_equal(expert.label(env), action)
        obs, *_ = env.step(action)
    grasp = expert.plan.grasp
    for _ in range(8):  # then an actor that stands still: a stall, far from the standoff
        _, fires = expert.act(obs, env, drives=False)
        label = expert.label(env)
        assert not fires and expert.plan.grasp == grasp
        assert np.abs(label[:3]).max() > 0.5  # still driving at the standoff, 0.3+ m away
        obs, *_ = env.step(np.zeros(6, np.float32))
    expert.act(obs, env)  # driving itself, the expert gives the grasp up after the stall
    assert expert.plan is None or expert.plan.grasp != grasp
