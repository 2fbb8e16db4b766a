"""The closed-loop simulator: scenario files (schema and rejection of bad files), the user's
trailer geometry, the pedestrians, short closed-loop trials with assertions on their metrics,
and tables that do not depend on how many workers ran them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hexguide.sim.pedestrians import Agent, Crowd
from hexguide.sim.scenario import (
    ScenarioError,
    builtin_scenarios,
    config_overrides,
    load_scenario,
    scenario_from_mapping,
)
from hexguide.sim.table import run_table
from hexguide.sim.trial import run_trial
from hexguide.sim.user import CaneUser, Intent, Push, user_wrench
from hexguide.sim.world import Box, Prism, polygon_prisms

MINIMAL = {"duration": 5.0, "start": [0.0, 0.0, 0.0]}


# ---------------------------------------------------------------------- scenario files
def test_every_builtin_scenario_loads_and_draws_reproducibly():
    names = builtin_scenarios()
    assert {"q1", "q2", "q3", "q4", "q5", "crowd"} <= set(names)
    for name in names:
        a, b = load_scenario(name, seed=3), load_scenario(name, seed=3)
        assert a == b
    # randomisation moves what it names, and only by the given range
    nominal = load_scenario("q4", seed=None)
    drawn = [load_scenario("q4", seed=s) for s in range(20)]
    times = [d.agents[0].start_time for d in drawn]
    assert len(set(times)) == 20
    assert all(abs(t - nominal.agents[0].start_time) <= 1.5 for t in times)
    sizes = [len(load_scenario("crowd", seed=s).agents) for s in range(30)]
    assert min(sizes) >= 6 and max(sizes) <= 12 and len(set(sizes)) > 3


@pytest.mark.parametrize(
    ("change", "key", "problem"),
    [
        ({"colour": "red"}, "colour", "unknown key"),
        (
            {"statics": [{"box": {"center": [3, 0], "size": [1, 1], "hue": 2}}]},
            "statics[0].box.hue",
            "unknown key",
        ),
        (
            {"statics": [{"cylinder": {"center": [3, 0], "radius": -0.2}}]},
            "statics[0].cylinder.radius",
            "must be > 0",
        ),
        ({"statics": [{"cylinder": {"center": [3, 0]}}]}, "statics[0].cylinder.radius", "missing"),
        ({"statics": [{"box": {"center": [0.1, 0], "size": [1, 1]}}]}, "start", "inside"),
        ({"statics": [{"cone": {}}]}, "statics[0]", "unknown shape"),
        ({"agents": [{"start": [1, 1], "speed": 1.0}]}, "agents[0]", "missing its motion"),
        (
            {"agents": [{"start": [1, 1], "velocity": [1, 0], "radius": 0}]},
            "agents[0].radius",
            "must be > 0",
        ),
        ({"start": [0, 0]}, "start", "3 finite numbers"),
        ({"duration": "long"}, "duration", "must be a number"),
        ({"cbf": "robot-only"}, "cbf", "must be one of"),
        ({"user": {"pushes": [{"t0": 2.0, "t1": 1.0}]}}, "user.pushes[0].t1", "must be"),
        (
            {"randomise": [{"key": "agents.3.start", "offset": [0, 1]}]},
            "randomise[0].key",
            "does not exist",
        ),
        (
            {"statics": [{"polygon": {"points": [[3, 0], [4, 1], [3, 1], [4, 0]]}}]},
            "statics[0].polygon.points",
            "the polygon",
        ),
        ({"config": {"mpc": {"barier": "paper"}}}, "mpc.barier", "unknown key"),
        ({"config": {"mpc": {"barrier": "ray"}}}, "mpc.barrier", "must be one of"),
    ],
)
def test_bad_scenario_files_name_the_file_the_key_and_the_problem(tmp_path, change, key, problem):
    import yaml

    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**MINIMAL, **change}))
    with pytest.raises(ScenarioError) as error:
        load_scenario(str(path))
    message = str(error.value)
    assert message.startswith(str(path)), message
    assert key in message and problem in message, message


def test_config_overrides_nest_dotted_keys_and_read_yaml_values():
    assert config_overrides(["mpc.barrier=paper", "mpc.S=[0.2, 0.2, 0.2]", "user.radius=0.3"]) == {
        "mpc": {"barrier": "paper", "S": [0.2, 0.2, 0.2]},
        "user": {"radius": 0.3},
    }
    assert config_overrides([]) == {}
    # exponents without a dot are numbers, as meant (YAML 1.1 alone reads them as strings)
    assert config_overrides(["mpc.kappa_robot=1e5", "mpc.R=[1, 2E-1, 1]", "x.name=1e5x"]) == {
        "mpc": {"kappa_robot": 1e5, "R": [1, 0.2, 1]},
        "x": {"name": "1e5x"},
    }
    for bad in ("mpc.barrier", "mpc..barrier=paper", "=3", "mpc.S=[0.2,"):
        with pytest.raises(ValueError, match="assignments"):
            config_overrides([bad])
    scenario = load_scenario("q4", seed=None).with_config(config_overrides(["mpc.barrier=paper"]))
    assert scenario.config["mpc"]["barrier"] == "paper"
    assert scenario.config["mpc"]["d_safe_user"] == 0.5  # the file's own keys are kept
    with pytest.raises(ScenarioError, match=r"mpc\.barier: unknown key"):
        load_scenario("q4", seed=None).with_config(config_overrides(["mpc.barier=paper"]))


def test_table_overrides_reach_every_trial():
    # a bad key fails once, before any trial runs; a good one changes what the trial does (q1
    # is the compliance experiment: a twentieth of the input weight R follows the user worse)
    from hexguide.sim.table import trial_job

    with pytest.raises(ScenarioError, match="unknown key"):
        run_table("q1", 1, variants=("robot-user-soft",), overrides={"mpc": {"nope": 1}})
    plain = trial_job(("q1", 0, "robot-user-soft", {}))
    same = trial_job(("q1", 0, "robot-user-soft", {"mpc": {"R": [1.0, 1.0, 1.0]}}))
    light = trial_job(("q1", 0, "robot-user-soft", {"mpc": {"R": [0.05, 0.05, 0.05]}}))
    timing = ("compute_p50", "compute_p99", "missed_deadlines", "real_time_factor")
    assert {k: v for k, v in same.items() if k not in timing} == {
        k: v for k, v in plain.items() if k not in timing
    }  # R = 1 is the default
    assert light["compliance_error"] > 1.5 * plain["compliance_error"]


def test_not_yaml_and_missing_files_are_rejected(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text("duration: [1, 2\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(str(bad))
    with pytest.raises(ScenarioError, match="no such scenario"):
        load_scenario(str(tmp_path / "absent.yaml"))


def test_walls_curbs_and_polygons_become_world_shapes():
    s = scenario_from_mapping(
        {
            **MINIMAL,
            "statics": [
                {"wall": {"from": [2, -1], "to": [2, 3], "thickness": 0.2}},
                {"curb": {"from": [4, -2], "to": [8, -2], "height": 0.12}},
                {
                    "polygon": {
                        "points": [[5, 1], [8, 1], [8, 2], [6, 2], [6, 4], [5, 4]],
                        "height": 0.8,
                    }
                },
            ],
        }
    )
    wall, curb = s.statics[0], s.statics[1]
    assert isinstance(wall, Box) and wall.size == pytest.approx((4.0, 0.2))
    assert curb.height == 0.12 and curb.center == pytest.approx((6.0, -2.0))
    prisms = s.statics[2:]
    assert all(isinstance(p, Prism) for p in prisms)
    # the L's area, 3 + 2, and its inner corner left free
    area = sum(_triangle_area(p.vertices) for p in prisms)
    assert area == pytest.approx(5.0)
    assert min(p.distance(7.0, 3.0) for p in prisms) == pytest.approx(1.0)


def _triangle_area(v):
    (x0, y0), (x1, y1), (x2, y2) = v
    return 0.5 * abs((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0))


def test_polygon_decomposition_covers_the_polygon_exactly():
    rng = np.random.default_rng(0)
    for _ in range(20):
        # star-shaped random polygons: simple by construction
        n = int(rng.integers(4, 10))
        angles = np.sort(rng.uniform(0, 2 * np.pi, n))
        radii = rng.uniform(0.5, 2.0, n)
        points = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
        prisms = polygon_prisms(points.tolist(), 1.0)
        shoelace = 0.5 * abs(
            np.dot(points[:, 0], np.roll(points[:, 1], -1))
            - np.dot(points[:, 1], np.roll(points[:, 0], -1))
        )
        assert sum(_triangle_area(p.vertices) for p in prisms) == pytest.approx(shoelace)


# ---------------------------------------------------------------------- the user
def test_the_user_trails_the_hinge_at_the_cane_length_and_cuts_corners():
    pose = np.array([0.0, 0.0, 0.0])
    user = CaneUser(pose)
    length = user.config.cane_length
    path_robot, path_user = [], []
    for k in range(400):  # 2 m straight, then a 90 degree left turn on a 1 m radius
        if k < 100:
            pose = pose + np.array([0.02, 0.0, 0.0])
        else:
            pose = pose + 0.02 * np.array([math.cos(pose[2]), math.sin(pose[2]), 1.0])
            pose[2] = min(pose[2], math.pi / 2)
        position = user.follow(pose)
        hinge = user.hinge(pose)
        assert np.hypot(*(position - hinge)) == pytest.approx(length, abs=1e-12)
        phi = user.cane_angle(pose)
        # phi as the planner and the body filter read it: the user at hinge - L (cos, sin)
        back = hinge - length * np.array([math.cos(pose[2] + phi), math.sin(pose[2] + phi)])
        np.testing.assert_allclose(back, position, atol=1e-12)
        path_robot.append(pose[:2].copy())
        path_user.append(position)
    # on the straight the cane stays straight
    assert user_cane_straight(path_robot[:100], path_user[:100])
    # in the turn the user walks inside the robot's arc (cuts the corner)
    centre = np.array([2.0, 1.0])
    in_turn = [p for p in path_user if p[0] > 2.05 and p[1] < 1.0]
    assert len(in_turn) > 20
    robot_r = [np.hypot(*(p - centre)) for p in path_robot[110:170]]
    assert min(robot_r) > 0.99
    user_r = [np.hypot(*(p - centre)) for p in in_turn]
    assert max(user_r) < min(robot_r)
    # and tends to the trailer's steady radius on a circle: sqrt(R_hinge^2 - L^2)
    hinge_radius = math.hypot(1.0, user.config.hinge_offset)
    steady = math.sqrt(hinge_radius**2 - length**2)
    assert steady < min(user_r) < steady + 0.02


def user_cane_straight(robot, user):
    return all(abs(u[1] - r[1]) < 1e-9 for r, u in zip(robot, user))


def test_pushes_ramp_and_the_intent_saturates():
    push = Push(1.0, 3.0, force=(20.0, 0.0), ramp=0.5)
    assert push.scale(0.9) == 0.0 and push.scale(1.25) == pytest.approx(0.5)
    assert push.scale(2.0) == 1.0 and push.scale(3.0) == 0.0
    intent = Intent(heading=0.0, speed=0.5, gain=60.0, max_force=25.0)
    w = user_wrench(0.0, (0.0, 0.0, 0.0), np.zeros(2), intents=(intent,))
    assert w[0] == pytest.approx(25.0) and w[1] == pytest.approx(0.0)  # 30 N asked, saturated
    # in a robot turned by 90 degrees the same world push is a lateral one in the base frame
    w = user_wrench(0.0, (0.0, 0.0, math.pi / 2), np.array([0.3, 0.0]), intents=(intent,))
    assert w[0] == pytest.approx(0.0, abs=1e-9) and w[1] == pytest.approx(-12.0)
    assert w[5] < 0  # it twists the robot back to the wanted heading


# ---------------------------------------------------------------------- pedestrians
def test_reactive_pedestrians_avoid_what_scripted_ones_walk_through():
    def crossing(reactive):
        crowd = Crowd(
            [Agent((-4.0, 0.0), 0.25, 1.7, 1.2, waypoints=((4.0, 0.0),), reactive=reactive)]
        )
        obstacle = (np.array([0.0, 0.0]), 0.3, np.zeros(2))
        gaps = []
        for k in range(400):
            crowd.step(0.02 * k, 0.02, [obstacle])
            gaps.append(np.hypot(*crowd.agents[0].position) - 0.55)
        return min(gaps), crowd.agents[0].position

    gap_scripted, _ = crossing(False)
    gap_reactive, end_reactive = crossing(True)
    assert gap_scripted < -0.5  # walks straight through
    assert gap_reactive > 0.0  # steps round it
    assert end_reactive[0] > 3.0  # and still gets where it was going


# ---------------------------------------------------------------------- trials
def test_q1_force_only_the_robot_moves_with_the_push_and_rests_after_it():
    result = run_trial(load_scenario("q1", seed=None), 0, keep_records=True)
    m = result.metrics
    assert m.success and m.cause == "timeout"
    records = result.records
    t = np.array([r.t for r in records])
    v = np.array([r.velocity for r in records])
    est = np.array([r.status.wrench for r in records])
    true = np.array([r.wrench for r in records])
    pushing = (t > 2.0) & (t < 4.0)
    assert v[pushing, 0].mean() > 0.1  # pushed forward: walks forward
    assert v[(t > 6.5) & (t < 8.0), 0].mean() < -0.1  # pulled: walks back
    assert abs(v[(t > 9.6) & (t < 10.0), 0]).max() < 0.02  # and comes to rest after it
    assert v[(t > 11.0) & (t < 12.5), 1].mean() > 0.05  # pushed sideways: steps sideways
    assert v[(t > 15.5) & (t < 17.0), 2].mean() > 0.1  # twisted: turns
    # the wrench reaches the planner through the torques and the RLS, close to the truth
    held = (t > 2.0) & (t < 3.8)
    assert abs(est[held, 0].mean() - true[held, 0].mean()) < 3.0
    assert m.wrench_error < 6.0


def test_q4_robot_user_soft_guides_the_user_past_the_pedestrian():
    result = run_trial(load_scenario("q4", seed=None), 2)
    m = result.metrics
    assert m.success and m.cause == "goal"
    assert m.min_user_clearance_moving > 0.0 and m.min_robot_clearance_moving > 0.0
    assert m.longest_infeasible == 0.0
    # every stage timed: a positive median, never above its p99
    assert set(m.compute_p99) >= {"perception", "mpc", "total"}
    assert all(0.0 < m.compute_p50[s] <= m.compute_p99[s] for s in m.compute_p99)


def test_tables_do_not_depend_on_the_number_of_workers():
    one = run_table("q1", 2, workers=1, variants=("robot-user-soft",))
    two = run_table("q1", 2, workers=2, variants=("robot-user-soft",))
    strip = ("compute_p50", "compute_p99", "missed_deadlines")
    assert [{k: v for k, v in r.items() if k not in strip} for r in one] == [
        {k: v for k, v in r.items() if k not in strip} for r in two
    ]


def test_tables_on_a_dask_cluster_equal_the_local_ones():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        remote = run_table("q1", 1, scheduler=cluster.scheduler_address, variants=("robot-soft",))
    local = run_table("q1", 1, workers=1, variants=("robot-soft",))
    strip = ("compute_p50", "compute_p99", "missed_deadlines")
    assert [{k: v for k, v in r.items() if k not in strip} for r in remote] == [
        {k: v for k, v in r.items() if k not in strip} for r in local
    ]


def test_scenario_files_are_documented():
    doc = (Path(__file__).resolve().parents[2] / "docs" / "simulation.md").read_text()
    for key in ("statics", "agents", "user", "functions", "cbf", "config", "randomise"):
        assert f"`{key}`" in doc
