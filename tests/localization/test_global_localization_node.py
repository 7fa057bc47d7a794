import pytest

from rosutil import run_rostest


@pytest.mark.ros
def test_global_localization_node_fuses_and_gates_fixes():
    run_rostest("global_localization.test")
