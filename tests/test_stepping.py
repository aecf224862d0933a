"""Guarded stepping: contact-free steps in one call are the single steps, bit for bit, and a call
whose steps meet a contact or blow up leaves the data as it found it."""

import mujoco
import numpy as np

from hoi_gym.sim.stepping import INTEGRATION, contact_free_steps, guarded_step, warning_counts

BALL = """<mujoco><option timestep="0.001"/><worldbody><geom type="plane" size="1 1 0.1"/>
<body pos="0 0 0.1"><freejoint/><geom size="0.05"/></body></worldbody></mujoco>"""  # 5 cm above the floor


def state(m, d):
    s = np.empty(mujoco.mj_stateSize(m, INTEGRATION))
    mujoco.mj_getState(m, d, s, INTEGRATION)
    return s


def test_contact_free_steps_are_the_single_steps():
    m = mujoco.MjModel.from_xml_string(BALL)
    batched, single = mujoco.MjData(m), mujoco.MjData(m)
    assert contact_free_steps(m, batched, 50)  # 1.2 cm of free fall
    for _ in range(50):
        assert guarded_step(m, single)
    np.testing.assert_array_equal(state(m, batched), state(m, single))
    assert batched.ncon == 0 and batched.maxuse_con == 0


def test_steps_that_meet_a_contact_or_blow_up_are_given_back():
    m = mujoco.MjModel.from_xml_string(BALL)
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, 50)
    before = state(m, d)
    assert not contact_free_steps(m, d, 100)  # it lands after about 100 ms of fall
    np.testing.assert_array_equal(state(m, d), before)
    assert d.maxuse_con == 0
    single = mujoco.MjData(m)
    mujoco.mj_setState(m, single, before, INTEGRATION)
    for _ in range(100):  # the caller steps on one at a time: the contact comes
        mujoco.mj_step(m, d)
        mujoco.mj_step(m, single)
    np.testing.assert_array_equal(state(m, d), state(m, single))
    assert d.maxuse_con > 0
    d.qvel[:] = 1e12  # a blow-up: MuJoCo resets the data and counts a warning
    before, counts = state(m, d), d.warning.number.copy()
    assert not contact_free_steps(m, d, 10)
    np.testing.assert_array_equal(state(m, d), before)
    np.testing.assert_array_equal(d.warning.number, counts)
    assert guarded_step(m, d, 10) is False and warning_counts(d).sum() == 1  # stepped singly it blows up once
