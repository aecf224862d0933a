"""Suite-wide settings, set before any test module imports the packages."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco
# No tqdm progress bars in captured output: a failing test's report would carry hundreds of bar
# updates. TQDM_DISABLE is tqdm's own switch (>= 4.66), read when tqdm is imported, for every bar
# that does not pass `disable` itself; tests of a function with a progress flag pass progress=False.
os.environ.setdefault("TQDM_DISABLE", "1")

import pytest  # noqa: E402


@pytest.fixture(scope="module")
def one_torch_thread():
    """One torch thread for a test module, as the learners' default (the suite runs a test process per
    core); torch is imported only by the modules that ask for it."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
