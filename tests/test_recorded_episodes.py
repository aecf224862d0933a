"""The envs reproduce the recorded episodes (tests/recorded_episodes.py): refactors keep behaviour."""

import numpy as np
import pytest

from recorded_episodes import FILE, cases, run


@pytest.mark.parametrize("name", sorted(cases()))
def test_env_reproduces_its_recorded_episodes(name):
    recorded = np.load(FILE)
    now = run(name)
    for key, value in now.items():
        expected = recorded[f"{name}/{key}"]
        assert value.shape == expected.shape, key
        # bit for bit on this machine's build; a tolerance far below any behaviour change for
        # another CPU's floating-point rounding
        np.testing.assert_allclose(value, expected, rtol=1e-7, atol=1e-9, err_msg=f"{name}: {key}")
