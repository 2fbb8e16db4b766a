"""Q1 on the MuJoCo hexapod, shortened: the bounds of the issue on the estimated wrench, the
robot moving under the push and coming to rest after release."""

import pytest

pytest.importorskip("mujoco")

from hexguide.experiments import q1_mujoco


@pytest.fixture(scope="module")
def results():
    return q1_mujoco.run_q1(hold=1.2, rest=1.0, seed=2)


@pytest.mark.parametrize("mode", ["standing", "walking"])
def test_estimation_error_within_bounds(results, mode):
    res = results[mode]
    bound = {"standing": 0.10, "walking": 0.25}[mode]
    for step in res["steps"]:
        for window in ("onset", "release"):
            assert step[window]["fraction"] <= bound, (mode, step["axis"], step["size"], window)
    assert res["passed"]


def test_robot_moves_with_the_force_and_stops_after_release(results):
    for step in results["standing"]["steps"]:
        assert step["peak_velocity"] > 0.15  # it walked under the push or twist
        assert step["v_tgt_at_rest"] == 0.0
        assert step["speed_at_rest"] < 0.02
    for step in results["walking"]["steps"]:
        assert step["v_tgt_at_rest"] == 0.0
