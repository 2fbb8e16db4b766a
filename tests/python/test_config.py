"""The robot's configuration tree: YAML round trip, errors that name the key's path, the
derived planner keys, one source for every default, and `hexguide config dump` / `check`."""

import dataclasses
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexguide import _core, cli
from hexguide.controller.config import ConfigError, GuideConfig, RobotConfig, WatchdogConfig
from hexguide.force import ForceConfig
from hexguide.perception import BodyFilterConfig, PerceptionConfig
from hexguide.planning import MPCConfig
from hexguide.tracking import MOTION_MODELS, TrackerConfig

# --- round trip --------------------------------------------------------------------------------


def _round_trip(config, tmp_path):
    path = tmp_path / "guide.yaml"
    path.write_text(config.to_yaml())
    return GuideConfig.from_yaml(path)


def test_defaults_round_trip(tmp_path):
    assert _round_trip(GuideConfig(), tmp_path) == GuideConfig()


def test_an_empty_file_is_the_defaults(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("")
    assert GuideConfig.from_yaml(path) == GuideConfig()


_positive = st.floats(0.01, 5.0, allow_nan=False, allow_infinity=False)
_triple = st.tuples(_positive, _positive, _positive)


@st.composite
def _watchdog(draw):
    slow = draw(st.floats(0.0, 2.0))
    return WatchdogConfig(
        cloud_slow_after=slow,
        cloud_stop_after=slow + draw(st.floats(0.01, 2.0)),
        pose_timeout=draw(st.floats(0.0, 1.0)),
        max_tick=draw(st.floats(0.001, 1.0)),
    )


@st.composite
def _perception(draw):
    # 15 m / resolution must give 3..4096 cells a side.
    resolution = draw(st.sampled_from([0.01, 0.02, 0.025, 0.05, 0.1, 0.2, 0.5, 1.0]))
    z_min = draw(st.floats(-3.0, 0.0))
    return PerceptionConfig(
        resolution=resolution,
        z_min=z_min,
        z_max=z_min + draw(st.floats(0.1, 4.0)),
        cluster_reach=draw(st.floats(0.01, 0.5)),
        voxel_size=draw(st.none() | st.floats(0.01, 0.5)),
        step_height=draw(st.floats(0.02, 0.3)),
        max_ellipses=draw(st.integers(1, 200)),
    )


@st.composite
def _tracking(draw):
    return TrackerConfig(
        d_max=draw(_positive),
        gate_sigmas=draw(_positive | st.just(float("inf"))),
        confirm_hits=draw(st.integers(1, 10)),
        include_tentative=draw(st.booleans()),
        q_static=draw(st.floats(0.0, 1.0)),
        leave_rate=draw(st.tuples(*[st.floats(0.0, 3.0)] * 3)),
    )


@st.composite
def _guide(draw):
    return GuideConfig(
        robot=RobotConfig(v_max=draw(_positive), alpha_max=draw(_positive)),
        user=BodyFilterConfig(cane_length=draw(st.floats(0.3, 1.5))),
        perception=draw(_perception()),
        tracking=draw(_tracking()),
        force=ForceConfig(
            max_velocity=draw(_triple),
            max_acceleration=draw(st.none() | _triple),
            initial_velocity=draw(st.sampled_from(["history", "zero"])),
        ),
        mpc=MPCConfig(
            horizon=draw(st.integers(1, 60)),
            Q=draw(st.tuples(*[st.floats(0.0, 10.0)] * 3)),
            cbf=draw(st.sampled_from(["none", "robot", "robot_user"])),
            osqp_eps_abs=draw(st.floats(1e-9, 1e-2)),
        ),
        watchdog=draw(_watchdog()),
    )


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(config=_guide())
def test_non_default_trees_round_trip(config, tmp_path):
    loaded = _round_trip(config, tmp_path)
    assert loaded == config
    assert loaded.to_yaml() == config.to_yaml()


def test_yaml_reads_exponents_without_a_dot(tmp_path):
    # YAML 1.1 would read 1e-4 as a string.
    path = tmp_path / "guide.yaml"
    path.write_text("tracking: {q_static: 1e-4, q_axis: 2E-3}\nmpc: {osqp_eps_abs: 1e-5}\n")
    config = GuideConfig.from_yaml(path)
    assert config.tracking.q_static == 1e-4
    assert config.tracking.q_axis == 2e-3
    assert config.mpc.osqp_eps_abs == 1e-5


# --- bad files ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("colour: blue\n", "colour: unknown key"),
        ("tracking: {d_maxx: 1.0}\n", "tracking.d_maxx: unknown key"),
        ("tracking: {d_max: -1}\n", "tracking.d_max: d_max must be > 0"),
        ("mpc: {horizon: 2.5}\n", "mpc.horizon: horizon must be an integer"),
        ("robot: {v_max: fast}\n", "robot.v_max:"),
        ("force: {max_velocity: [0.5, 0.5]}\n", "force.max_velocity:"),
        ("perception: {z_min: 3}\n", "perception.z_min: z_min must be < z_max"),
        ("perception: {z_min: 1.0, z_max: 0.5}\n", "perception: z_min must be < z_max"),
        (
            "watchdog: {cloud_slow_after: 0.5, cloud_stop_after: 0.4}\n",
            "watchdog: cloud_stop_after must be > cloud_slow_after",
        ),
        ("mpc: {v_max: 1}\n", "mpc.v_max: is set by robot.v_max"),
        ("mpc: {v_max: -1}\n", "mpc.v_max: is set by robot.v_max"),
        ("mpc: {s: 1.2}\n", "mpc.s: is set by user.hinge_offset + user.cane_length"),
        ("tracking: 3\n", "tracking: must be a mapping"),
        ("[1, 2, 3]\n", "config: must be a mapping"),
    ],
)
def test_bad_files_name_the_key(tmp_path, text, fragment):
    path = tmp_path / "guide.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        GuideConfig.from_yaml(path)
    message = str(error.value)
    assert message.startswith(f"{path}: "), message
    assert fragment in message, message


def test_derived_key_names_the_key_that_sets_it():
    with pytest.raises(ConfigError, match=r"robot\.v_max"):
        GuideConfig.from_mapping({"mpc": {"v_max": 1}})


def test_a_file_that_is_not_yaml(tmp_path):
    path = tmp_path / "guide.yaml"
    path.write_text("tracking: {d_max: [1.0\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        GuideConfig.from_yaml(path)


def test_a_missing_file(tmp_path):
    path = tmp_path / "absent.yaml"
    with pytest.raises(ConfigError, match="cannot read configuration file") as error:
        GuideConfig.from_yaml(path)
    assert str(path) in str(error.value)


def test_config_error_is_a_value_error():
    assert issubclass(ConfigError, ValueError)


# --- derived values ----------------------------------------------------------------------------


def test_planner_limits_and_cane_length_are_derived():
    config = GuideConfig(robot=RobotConfig(v_max=0.4))
    assert config.mpc.v_max == 0.4
    assert config.mpc.s == config.user.hinge_offset + config.user.cane_length
    robot = RobotConfig(w_max=0.7, a_max=0.5, alpha_max=1.5)
    config = GuideConfig(robot=robot, user=BodyFilterConfig(hinge_offset=0.2, cane_length=0.8))
    assert (config.mpc.w_max, config.mpc.a_max, config.mpc.alpha_max) == (0.7, 0.5, 1.5)
    assert config.mpc.s == 0.2 + 0.8


def test_derived_keys_are_not_dumped():
    assert set(GuideConfig().to_mapping()["mpc"]) & set(GuideConfig.derived_fields["mpc"]) == set()


def test_a_conflicting_planner_value_is_refused():
    with pytest.raises(ValueError, match=r"mpc\.v_max is set by robot\.v_max"):
        GuideConfig(robot=RobotConfig(v_max=0.4), mpc=MPCConfig(v_max=0.5))


# --- one source per default ----------------------------------------------------------------------


def test_tracker_defaults_are_the_cpp_structs():
    tracker = TrackerConfig()
    cpp_filter = _core.ObstacleFilterConfig()
    for name in dir(cpp_filter):
        if name.startswith("_") or name == "validate":
            continue
        expected = getattr(cpp_filter, name)
        if isinstance(expected, list):
            expected = tuple(expected)
        if name == "single_model":  # by name in Python
            assert MOTION_MODELS[tracker.motion_model] == expected
            continue
        assert getattr(tracker, name) == expected, name
    lifecycle = _core.TrackLifecycleConfig()
    for name in ("confirm_hits", "tentative_timeout", "coast_timeout"):
        assert getattr(tracker, name) == getattr(lifecycle, name), name


def test_perception_window_and_band_defaults_are_the_cpp_crop_box():
    box = _core.CropBox()
    perception = PerceptionConfig()
    assert (perception.window_size, perception.z_min, perception.z_max) == (
        box.size,
        box.z_min,
        box.z_max,
    )
    # The floor beyond a drop-off must still be seen (stairs down, a platform edge).
    assert perception.z_min <= -1.0


def test_every_section_is_the_stage_config():
    sections = {
        f.name: type(getattr(GuideConfig(), f.name)) for f in dataclasses.fields(GuideConfig)
    }
    assert sections["tracking"] is TrackerConfig
    assert sections["perception"] is PerceptionConfig
    assert sections["mpc"] is MPCConfig


# --- command line ------------------------------------------------------------------------------


def test_cli_dump_loads_back_equal(capsys, tmp_path):
    assert cli.main(["config", "dump"]) == 0
    out = capsys.readouterr().out
    path = tmp_path / "dumped.yaml"
    path.write_text(out)
    assert GuideConfig.from_yaml(path) == GuideConfig()
    assert yaml.safe_load(out)["tracking"]["d_max"] == TrackerConfig().d_max


def test_cli_dump_from_a_file_fills_in_the_defaults(capsys, tmp_path):
    path = tmp_path / "guide.yaml"
    path.write_text("robot: {v_max: 0.4}\ntracking: {d_max: 0.8}\n")
    assert cli.main(["config", "dump", "--from", str(path)]) == 0
    out = capsys.readouterr().out
    tree = yaml.safe_load(out)
    assert tree["robot"]["v_max"] == 0.4
    assert tree["tracking"]["d_max"] == 0.8
    assert tree["tracking"]["gate_sigmas"] == TrackerConfig().gate_sigmas
    assert set(tree) == {f.name for f in dataclasses.fields(GuideConfig)}
    full = tmp_path / "full.yaml"
    full.write_text(out)
    assert GuideConfig.from_yaml(full) == GuideConfig.from_yaml(path)


def test_cli_check_good_and_bad_files(capsys, tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text("mpc: {horizon: 30}\n")
    assert cli.main(["config", "check", str(good)]) == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == "ok"
    assert captured.err == ""

    bad = tmp_path / "bad.yaml"
    bad.write_text("tracking: {d_max: -1}\n")
    assert cli.main(["config", "check", str(bad)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("hexguide: error: ")
    assert "tracking.d_max" in captured.err


def test_cli_check_a_missing_file(capsys, tmp_path):
    assert cli.main(["config", "check", str(tmp_path / "absent.yaml")]) == 2
    assert "cannot read configuration file" in capsys.readouterr().err


# --- docs/configuration.md -----------------------------------------------------------------------

DOC = Path(__file__).resolve().parents[2] / "docs" / "configuration.md"


def _yaml_blocks():
    return re.findall(r"```yaml\n(.*?)```", DOC.read_text(), flags=re.S)


def test_documented_defaults_are_the_dump():
    assert _yaml_blocks()[-1] == GuideConfig().to_yaml(), (
        "docs/configuration.md's default listing is stale: replace its last yaml block with "
        "the output of `hexguide config dump`"
    )


def test_documented_example_loads(tmp_path):
    path = tmp_path / "example.yaml"
    path.write_text(_yaml_blocks()[0])
    config = GuideConfig.from_yaml(path)
    assert config.mpc.v_max == config.robot.v_max == 0.4
    assert config.mpc.s == config.user.hinge_offset + 0.75
