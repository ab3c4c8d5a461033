import os

import mujoco
import pytest
from hypothesis import settings

# CI runs the same examples every time (no flaky reds from a lucky draw); set
# HYPOTHESIS_PROFILE=explore to search new ones locally.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(autouse=True)
def no_mujoco_callback_left_installed():
    yield
    assert mujoco.get_mjcb_passive() is None, "a test left an mjcb_passive callback installed"
