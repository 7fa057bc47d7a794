import pytest

from rosutil import run_rostest


@pytest.mark.ros
@pytest.mark.sim
def test_sim_bridge_runs_on_ode():
    run_rostest("sim_ode.test")
