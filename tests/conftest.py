import mujoco
import pytest


@pytest.fixture(autouse=True)
def no_mujoco_callback_left_installed():
    yield
    assert mujoco.get_mjcb_passive() is None, "a test left an mjcb_passive callback installed"
