"""HandoverSim's release and status rules, the observation cloud and the grasp-phase waypoints
(hoi_gym.tasks.handover), on hand-built cases."""

import numpy as np
import pytest

from hoi_gym.tasks.handover import (MAX_TIME, ReleaseCounters, Status, StatusState, approach_waypoints, in_pad_region,
                                    merge_clouds, release_step, resample, retreat_waypoints, status_name, status_step)

GOAL = np.array([0.61, -0.20, 1.25])
FAR = GOAL + [0.0, 0.0, 0.5]
STEPS = 100  # 0.1 s at the 1 ms step
MAX = int(MAX_TIME * 1000)


def step(state=StatusState(), **facts):
    args = dict(human_contact=False, released=True, fingers_hold=True, object_touches_table_or_other=False,
                object_z=1.1, hand_pos=FAR, steps=10, success_steps_needed=STEPS, max_steps=MAX)
    return status_step(state, **{**args, **facts})


def test_pad_region_bounds():
    points = [[0.0, 0.0, 0.03], [0.0109, -0.0089, 0.0001], [0.012, 0.0, 0.03], [0.0, 0.0, 0.056], [0.0, 0.0, 0.0]]
    assert in_pad_region(points).tolist() == [True, True, False, False, False]


def test_release_needs_both_pads_or_a_push_for_the_whole_time():
    counters, released = ReleaseCounters(), False
    for _ in range(STEPS - 1):
        counters, released = release_step(counters, (True, True), True, STEPS)
    assert not released
    _, released = release_step(counters, (True, True), True, STEPS)
    assert released
    counters, _ = release_step(counters, (True, False), True, STEPS)  # one pad only: neither condition
    assert counters == ReleaseCounters(0, 0)
    for k in range(STEPS):  # pushed with no pad in contact: the passive release
        counters, released = release_step(counters, (False, False), True, STEPS)
    assert released and counters.passive == STEPS
    assert release_step(ReleaseCounters(), (False, False), False, 1) == (ReleaseCounters(0, 0), False)


def test_contact_fails_at_any_time_also_at_the_first_step():
    _, status = step(human_contact=True, released=False, steps=1)
    assert status == Status.CONTACT and status_name(status) == "contact"


def test_nothing_but_contact_before_the_release():
    _, status = step(released=False, fingers_hold=False, object_z=0.5, hand_pos=GOAL)
    assert status == Status.RUNNING and status_name(status) == "running"


def test_drop_below_the_table_top_or_touching_it_is_sticky():
    state, status = step(fingers_hold=False, object_z=0.919)
    assert status == Status.DROP and state.dropped
    _, status = step(fingers_hold=False, object_touches_table_or_other=True)
    assert status == Status.DROP
    _, status = step(state, fingers_hold=True, hand_pos=GOAL)  # caught again: still dropped
    assert status == Status.DROP
    _, status = step(fingers_hold=False, object_z=0.921)  # in the air, not held: not (yet) a drop
    assert status == Status.RUNNING


def test_success_needs_both_fingers_in_the_goal_for_the_whole_time():
    state = StatusState()
    for _ in range(STEPS - 1):
        state, status = step(state, hand_pos=GOAL + [0.149, 0.0, 0.0])
        assert status == Status.RUNNING
    _, status = step(state, hand_pos=GOAL)
    assert status == Status.SUCCESS
    state, _ = step(state, hand_pos=GOAL + [0.151, 0.0, 0.0])  # leaving the sphere restarts the count
    assert state.success_steps == 0
    state, _ = step(StatusState(success_steps=50), fingers_hold=False)  # one finger off: restarts too
    assert state.success_steps == 0


def test_timeout_at_13_s_unless_success_and_failures_add_up():
    _, status = step(steps=MAX - 1)
    assert status == Status.RUNNING
    _, status = step(steps=MAX)
    assert status == Status.TIMEOUT
    _, status = step(StatusState(success_steps=STEPS - 1), hand_pos=GOAL, steps=MAX)
    assert status == Status.SUCCESS
    _, status = step(human_contact=True, fingers_hold=False, object_z=0.5, steps=MAX)
    assert status == Status.CONTACT | Status.DROP | Status.TIMEOUT and status_name(status) == "contact+drop+timeout"


@pytest.mark.parametrize("flag", list(Status))
def test_status_names(flag):
    assert status_name(flag) in ("running", "success", "contact", "drop", "timeout")


def test_resample_draws_without_repeats_or_pads_with_repeats():
    rng = np.random.default_rng(0)
    points = np.arange(30.0).reshape(10, 3)
    fewer = resample(points, 4, rng)
    assert len({tuple(p) for p in fewer}) == 4 and all(p in points for p in fewer)
    more = resample(points, 25, rng)
    np.testing.assert_array_equal(more[:10], points)  # every point once, in order, then random repeats
    assert more.shape == (25, 3) and np.isin(more[10:, 0], points[:, 0]).all()


def test_merge_clouds_shares_896_to_128_and_marks_the_classes():
    rng = np.random.default_rng(0)
    obj, hand = np.full((50, 3), 1.0), np.full((5, 3), 2.0)
    both = merge_clouds(obj, hand, rng)
    assert both.shape == (1024, 5) and both.dtype == np.float32
    np.testing.assert_array_equal(both[:896], np.tile([1, 1, 1, 1, 0], (896, 1)))
    np.testing.assert_array_equal(both[896:], np.tile([2, 2, 2, 0, 1], (128, 1)))
    only_object = merge_clouds(obj, np.zeros((0, 3)), rng)
    np.testing.assert_array_equal(only_object[:, 3:], np.tile([1, 0], (1024, 1)))  # no hand seen: all object
    only_hand = merge_clouds(np.zeros((0, 3)), hand, rng)
    np.testing.assert_array_equal(only_hand[:, 3:], np.tile([0, 1], (1024, 1)))
    np.testing.assert_array_equal(merge_clouds(np.zeros((0, 3)), np.zeros((0, 3)), rng), np.zeros((1024, 5)))


def test_approach_waypoints_go_8_cm_along_the_gripper_axis_in_4():
    rot = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # the gripper's z axis is the world's +y
    np.testing.assert_allclose(approach_waypoints(np.array([0.5, 0.0, 1.0]), rot),
                               [[0.5, 0.02, 1.0], [0.5, 0.04, 1.0], [0.5, 0.06, 1.0], [0.5, 0.08, 1.0]])


def test_retreat_waypoints_step_3_cm_to_the_goal_as_the_reference():
    start = GOAL + [0.0, 0.0, -0.10]
    path = retreat_waypoints(start)
    assert len(path) == 4  # ceil(0.10 / 0.03)
    np.testing.assert_allclose(np.diff(np.vstack([start, path]), axis=0), np.tile([0, 0, 0.03], (4, 1)), atol=1e-12)
    np.testing.assert_allclose(path[-1], GOAL + [0, 0, 0.02])  # one step may overshoot by less than a step
    np.testing.assert_allclose(retreat_waypoints(GOAL), [GOAL])
