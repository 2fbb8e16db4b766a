"""The detour that leads the user round a static obstacle on the push line: analytic turns past
a round obstacle, its rays against an independent segment-to-ellipse distance (the ellipse as a
dense polygon), its side keeping, and the closed loop of a push at a box with no route."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexguide import _core
from hexguide.planning.cbf import ellipse_signed_distance
from hexguide.planning.detour import Detour, DetourConfig
from hexguide.sim.scenario import scenario_from_mapping
from hexguide.sim.trial import run_trial

CFG = DetourConfig()


def _segment_distance(start, direction, length, ellipse, boundary_points=4000):
    """Distance from the segment to the ellipse, 0 if it crosses it: the ellipse as a dense
    polygon of boundary points, each against the segment (independent of the closed forms)."""
    cx, cy, a, b, th = ellipse
    psi = np.linspace(0.0, 2.0 * np.pi, boundary_points, endpoint=False)
    local = np.stack([a * np.cos(psi), b * np.sin(psi)], axis=-1)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    boundary = local @ rot.T + [cx, cy]
    rel = boundary - start
    t = np.clip(rel @ direction, 0.0, length)
    gaps = np.linalg.norm(rel - t[:, None] * direction, axis=1)
    # a segment that starts inside or crosses the boundary
    inside = (
        ((np.array(start) - [cx, cy]) @ rot[:, 0] / a) ** 2
        + ((np.array(start) - [cx, cy]) @ rot[:, 1] / b) ** 2
    ) < 1.0
    return 0.0 if inside else float(gaps.min())


def _start_distance(pose, ellipses):
    return min(_segment_distance(pose[:2], np.array([1.0, 0.0]), 0.0, e) for e in ellipses)


def _reference_cells(position, heading, ellipses, limit, spacing, n):
    """The detour's grid by brute force: numpy's signed distance of every cell centre to every
    ellipse (planning/cbf.py, not the C++ kernel's distance)."""
    u = np.array([math.cos(heading), math.sin(heading)])
    left = np.array([-u[1], u[0]])
    along = spacing * np.arange(2 * n + 1)
    across = spacing * np.arange(-n, n + 1)
    cells = np.asarray(position) + across[:, None, None] * left + along[None, :, None] * u
    d = ellipse_signed_distance(cells[:, :, None, :], np.asarray(ellipses)[None, None])
    return d.min(axis=2) < limit, d.min(axis=2)


@settings(max_examples=60, deadline=None)
@given(
    ellipses=st.lists(
        st.tuples(
            st.floats(-3.0, 6.0),
            st.floats(-4.0, 4.0),
            st.floats(0.02, 4.0),
            st.floats(0.02, 2.0),
            st.floats(-4.0, 4.0),
        ),
        min_size=1,
        max_size=5,
    ),
    heading=st.floats(-4.0, 4.0),
    limit=st.floats(-0.3, 0.8),
    spacing=st.sampled_from([0.05, 0.1, 0.17]),
)
def test_the_blocked_cells_are_exactly_those_nearer_than_the_limit(
    ellipses, heading, limit, spacing
):
    position = (0.4, -0.3)
    n = 20
    got = _core.detour_blocked_cells(*position, heading, spacing, n, np.array(ellipses), limit)
    expected, distance = _reference_cells(position, heading, ellipses, limit, spacing, n)
    assert got.shape == (2 * n + 1, 2 * n + 1) and got.dtype == np.bool_
    # cells within a micrometre of the limit may go either way (two distance solvers)
    decided = np.abs(distance - limit) > 1e-6
    assert np.array_equal(got[decided], expected[decided])


def test_the_grid_kernel_refuses_bad_arguments_by_name():
    good = np.array([[1.0, 0.0, 0.3, 0.3, 0.0]])
    with pytest.raises(ValueError, match="spacing"):
        _core.detour_blocked_cells(0.0, 0.0, 0.0, 0.0, 5, good, 0.5)
    with pytest.raises(ValueError, match="n must"):
        _core.detour_blocked_cells(0.0, 0.0, 0.0, 0.1, 10**6, good, 0.5)
    with pytest.raises(ValueError, match="ellipses"):
        _core.detour_blocked_cells(0.0, 0.0, 0.0, 0.1, 5, np.zeros((1, 4)), 0.5)
    with pytest.raises(ValueError, match="axes"):
        _core.detour_blocked_cells(0.0, 0.0, 0.0, 0.1, 5, [[1.0, 0.0, 0.0, 0.3, 0.0]], 0.5)
    with pytest.raises(ValueError, match="finite"):
        _core.detour_blocked_cells(math.nan, 0.0, 0.0, 0.1, 5, good, 0.5)
    with pytest.raises(ValueError, match="limit"):
        _core.detour_blocked_cells(0.0, 0.0, 0.0, 0.1, 5, good, math.inf)


def _analytic_turn(distance, radius, clearance):
    """The smallest turn on the grid for a circle of radius r straight ahead at D: the leg at
    turn d must reach the lateral offset w = c + r (from there the push's line is clear) within
    `lookahead`, before it comes within w of the centre, which it first does at
    t1 = D cos d - sqrt(w^2 - D^2 sin^2 d) unless D sin d >= w (never)."""
    w = clearance + radius
    for k in range(1, round(CFG.max_turn / CFG.turn_step) + 1):
        d = k * CFG.turn_step
        reach = w / math.sin(d)
        if reach > CFG.lookahead:
            continue
        if distance * math.sin(d) >= w:
            return d
        if reach <= distance * math.cos(d) - math.sqrt(w**2 - (distance * math.sin(d)) ** 2):
            return d
    raise AssertionError("no turn clears it")


@pytest.mark.parametrize("distance", [1.6, 2.0, 2.4])
@pytest.mark.parametrize("radius", [0.2, 0.4])
def test_a_round_obstacle_ahead_is_passed_at_the_smallest_clear_turn(distance, radius):
    clearance = 0.5
    detour = Detour(CFG)
    out = detour.steer(
        [0.0, 0.0, 0.0], [0.4, 0.0, 0.1], [[distance, 0.0, radius, radius, 0.0]], clearance
    )
    # the cells are `spacing` wide: a leg's cells lie within half a cell of it, so the turn
    # found may differ from the continuous one by one step
    expected = _analytic_turn(distance, radius, clearance)
    assert abs(abs(detour.turn) - expected) <= CFG.turn_step + 1e-9
    # at the push's own speed, its twist unchanged, turned by exactly that
    assert math.hypot(out[0], out[1]) == pytest.approx(0.4)
    assert out[2] == 0.1
    assert math.atan2(out[1], out[0]) == pytest.approx(detour.turn)


def test_the_body_frame_push_is_turned_in_the_world_the_same_way():
    # the same scene rotated by 1 rad, the robot facing 0.5 rad off its push
    rot = 1.0
    pose = [1.0, -2.0, rot - 0.5]
    push = [0.4 * math.cos(0.5), 0.4 * math.sin(0.5), 0.0]
    centre = np.array([1.0, -2.0]) + 2.0 * np.array([math.cos(rot), math.sin(rot)])
    turned = Detour(CFG)
    turned.steer(pose, push, [[*centre, 0.3, 0.3, 0.0]], 0.5)
    plain = Detour(CFG)
    plain.steer([0.0, 0.0, 0.0], [0.4, 0.0, 0.0], [[2.0, 0.0, 0.3, 0.3, 0.0]], 0.5)
    assert turned.turn == pytest.approx(plain.turn) and turned.turn != 0.0


def test_the_push_passes_unchanged_when_its_line_is_clear_slow_or_boxed_in():
    detour = Detour(CFG)
    push = np.array([0.4, 0.0, 0.0])
    # clear: the obstacle beside the line by more than the clearance
    beside = [[1.5, 1.0, 0.3, 0.3, 0.0]]
    assert np.array_equal(detour.steer([0, 0, 0], push, beside, 0.5), push) and detour.turn == 0
    # no obstacles at all
    assert np.array_equal(detour.steer([0, 0, 0], push, np.zeros((0, 5)), 0.5), push)
    # too slow to be a walk (standing, or a twist)
    ahead = [[1.5, 0.0, 0.3, 0.3, 0.0]]
    slow = np.array([0.01, 0.0, 0.5])
    assert np.array_equal(detour.steer([0, 0, 0], slow, ahead, 0.5), slow)
    # boxed in: a ring of posts, no direction clear; the barriers decide
    ring = [[2 * math.cos(a), 2 * math.sin(a), 0.35, 0.35, 0.0] for a in np.linspace(-2, 2, 9)]
    assert np.array_equal(detour.steer([0, 0, 0], push, ring, 0.5), push) and detour.turn == 0
    # switched off
    off = Detour(DetourConfig(enabled=False))
    assert np.array_equal(off.steer([0, 0, 0], push, ahead, 0.5), push)


def test_walking_on_beside_a_face_inside_the_clearance_is_not_a_block():
    # a long wall along the walk 0.3 m to the left, closer than the 0.5 m clearance: walking on
    # parallel to it keeps the distance (to 1.4 mm over the ray), so the push passes
    wall = [[3.0, 0.3 + 0.1, 6.0, 0.1, 0.0]]
    detour = Detour(CFG)
    push = np.array([0.4, 0.0, 0.0])
    assert np.array_equal(detour.steer([2.0, 0.0, 0.0], push, wall, 0.5), push)
    # towards it, it is: the turn is away from the wall
    detour.steer([2.0, 0.0, 0.0], [0.4 * math.cos(0.4), 0.4 * math.sin(0.4), 0.0], wall, 0.5)
    assert detour.turn < 0.0


def test_the_chosen_side_is_kept_until_the_other_is_clearer_by_the_hysteresis():
    detour = Detour(CFG)
    push = [0.4, 0.0, 0.0]
    # a post a little left of the line: the smaller turn is to the right
    detour.steer([0, 0, 0], push, [[2.0, 0.1, 0.3, 0.3, 0.0]], 0.5)
    first = detour.turn
    assert first < 0.0
    # the post drifts a little right of the line: left would now be a smaller turn, but not by
    # the hysteresis, so the robot keeps going right
    detour.steer([0, 0, 0], push, [[2.0, -0.1, 0.3, 0.3, 0.0]], 0.5)
    assert detour.turn < 0.0
    fresh = Detour(CFG)
    fresh.steer([0, 0, 0], push, [[2.0, -0.1, 0.3, 0.3, 0.0]], 0.5)
    assert fresh.turn > 0.0 and abs(fresh.turn) < abs(detour.turn)
    # once the line is clear the side is forgotten
    detour.steer([0, 0, 0], push, [[2.0, 3.0, 0.3, 0.3, 0.0]], 0.5)
    assert detour.turn == 0.0
    detour.steer([0, 0, 0], push, [[2.0, -0.1, 0.3, 0.3, 0.0]], 0.5)
    assert detour.turn > 0.0


_ellipse = st.tuples(
    st.floats(0.5, 3.0),  # distance ahead
    st.floats(-1.5, 1.5),  # lateral offset
    st.floats(0.05, 1.5),
    st.floats(0.05, 1.5),
    st.floats(-math.pi, math.pi),
)


# The detour tests cells `spacing` wide: a point of a leg or a line lies within half a spacing
# of a sample along it, and the sample within half a cell's diagonal of its cell's centre.
GRID = 0.5 * CFG.spacing * (1.0 + math.sqrt(2.0))


def _dogleg_clear(pose, heading, turn, ellipses, limit, slack):
    """Whether some leg along `turn`, at most `lookahead` long and `limit` - slack clear,
    ends where the push's line is `limit` - slack clear for `lookahead` (independent
    distances, the leg's ends sampled at `spacing`)."""
    leg = np.array([math.cos(heading + turn), math.sin(heading + turn)])
    line = np.array([math.cos(heading), math.sin(heading)])
    for t in np.arange(0.0, CFG.lookahead + 1e-9, CFG.spacing):
        if t > 0 and min(_segment_distance(pose[:2], leg, t, e) for e in ellipses) < limit - slack:
            return False
        end = pose[:2] + t * leg
        if min(_segment_distance(end, line, CFG.lookahead, e) for e in ellipses) >= limit - slack:
            return True
    return False


@settings(max_examples=100, deadline=None)
@given(
    obstacles=st.lists(_ellipse, min_size=1, max_size=4),
    heading=st.floats(-math.pi, math.pi),
    clearance=st.floats(0.2, 0.6),
)
def test_a_turned_push_leads_down_a_clear_leg_to_a_clear_line(obstacles, heading, clearance):
    pose = np.array([0.3, -0.2, heading])
    c, s = math.cos(heading), math.sin(heading)
    ellipses = [
        [0.3 + c * d - s * y, -0.2 + s * d + c * y, a, b, th] for d, y, a, b, th in obstacles
    ]
    start = _start_distance(pose, ellipses)
    if start < 0.1:
        return  # the robot inside or at an obstacle: not a scene it can be in
    detour = Detour(CFG)
    out = detour.steer(pose, [0.4, 0.0, 0.0], ellipses, clearance)
    limit = min(clearance, start - 0.02)
    if detour.turn == 0.0:
        assert np.allclose(out, [0.4, 0.0, 0.0])
        return
    # its own line was not clear; the turn's leg reaches a clear line
    assert not _dogleg_clear(pose, heading, 0.0, ellipses, limit, -GRID)
    assert _dogleg_clear(pose, heading, detour.turn, ellipses, limit, GRID)
    # and no smaller turn, either side, did
    for k in range(round(abs(detour.turn) / CFG.turn_step)):
        for sign in (1, -1):
            turn = sign * k * CFG.turn_step
            assert not _dogleg_clear(pose, heading, turn, ellipses, limit, -GRID)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("lookahead", 0.0),
        ("spacing", -1.0),
        ("max_turn", 4.0),
        ("margin", -0.1),
        ("turn_step", math.nan),
    ],
)
def test_config_is_validated_by_name(name, value):
    with pytest.raises(ValueError, match=name):
        DetourConfig(**{name: value})


def test_inputs_are_validated_by_name():
    detour = Detour(CFG)
    with pytest.raises(ValueError, match="pose"):
        detour.steer([0, 0], [0.4, 0, 0], np.zeros((0, 5)), 0.5)
    with pytest.raises(ValueError, match="v_tgt"):
        detour.steer([0, 0, 0], [math.nan, 0, 0], np.zeros((0, 5)), 0.5)
    with pytest.raises(ValueError, match="statics"):
        detour.steer([0, 0, 0], [0.4, 0, 0], np.zeros((2, 4)), 0.5)
    with pytest.raises(ValueError, match="clearance"):
        detour.steer([0, 0, 0], [0.4, 0, 0], np.zeros((0, 5)), -1.0)
    with pytest.raises(TypeError, match="config"):
        Detour({"lookahead": 2.0})  # type: ignore[arg-type]


def test_the_controller_turns_the_planners_target_and_not_the_users_push():
    from hexguide.controller import GuideConfig, GuideController
    from hexguide.controller.guide import _Clock
    from hexguide.planning import MPCConfig, Route

    config = GuideConfig(mpc=MPCConfig.for_functions(fc=True, gn=False, oa=True))
    controller = GuideController(config)
    push = np.array([0.4, 0.0, 0.0])
    controller._v_tgt = push.copy()
    horizon = config.mpc.horizon
    crate = np.broadcast_to([2.0, 0.0, 0.3, 0.4, 0.0], (1, horizon + 1, 5)).copy()
    clock = _Clock()
    goal = controller._push_goal(np.zeros(3), crate, clock)
    assert controller.detour.turn != 0.0 and "detour" in clock.ran
    assert math.atan2(goal[1], goal[0]) == pytest.approx(controller.detour.turn)
    # the user's push, which the status reports and the compliance error is measured against
    assert np.array_equal(controller._v_tgt, push)
    # a pedestrian on the line is left to the barriers
    walking = crate.copy()
    walking[0, :, 1] += np.linspace(0.0, 2.0, horizon + 1)
    clock = _Clock()
    assert np.array_equal(controller._push_goal(np.zeros(3), walking, clock), push)
    assert controller.detour.turn == 0.0
    # with a route the global planner has chosen the way round: no detour stage at all
    controller.set_route(Route([[0.0, 0.0], [5.0, 0.0]]))
    clock = _Clock()
    assert np.array_equal(controller._push_goal(np.zeros(3), crate, clock), push)
    assert "detour" not in clock.ran


def _push_at_a_wide_box(detour: bool):
    # not one of the built-in scenarios: one wide crate a little off the push line, no walls,
    # a user who walks slower and pushes a little to the left
    return scenario_from_mapping(
        {
            "name": "wide-crate",
            "duration": 30.0,
            "start": [0.0, 0.0, 0.0],
            "goal": [8.0, 0.0],
            "goal_tolerance": 2.0,
            "functions": {"fc": True, "gn": False, "oa": True},
            "user": {
                "intents": [
                    {"heading": 0.04, "speed": 0.38, "t0": 0.5, "gain": 60.0, "max_force": 30.0}
                ]
            },
            "statics": [
                {"box": {"center": [3.6, 0.25], "size": [0.6, 1.3], "yaw": 0.15, "height": 0.8}}
            ],
            "config": {"detour": {"enabled": detour}},
        },
        seed=None,
    ).with_cbf("robot-user-soft")


def test_the_robot_leads_its_pushing_user_round_a_crate_on_the_push_line():
    led = run_trial(_push_at_a_wide_box(True), 0, keep_records=True)
    assert led.metrics.cause == "goal" and led.metrics.success
    assert led.metrics.min_user_clearance_static > 0.05
    assert led.metrics.min_robot_clearance_static > 0.05
    turns = np.array([r.status.detour_turn for r in led.records])
    assert np.any(turns != 0.0)
    # timed as a stage of its own
    assert 0.0 < led.metrics.compute_p50["detour"] <= led.metrics.compute_p99["detour"]
    # without the detour the barriers stop the robot at the crate's face for good
    stuck = run_trial(_push_at_a_wide_box(False), 0)
    assert stuck.metrics.cause == "timeout"
