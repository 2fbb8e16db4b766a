"""One seeded trial of a scenario through the whole `GuideController`, and its metrics.

The chain is the robot's: simulated LiDAR points -> perception -> tracking -> FC-MPC; the user's
true wrench -> joint-torque measurements (`StandingMeasurements`) -> the controller's RLS
estimator -> compliance. Trials are reproducible: every random source is seeded from the trial's
seed, and the planner runs with an iteration cap instead of a wall-clock limit so that a trial's
outcome does not depend on the machine's load (see docs/simulation.md).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Dict, List, Optional

import numpy as np

from ..controller import GuideConfig, GuideController
from ..planning import Route, plan_route
from .closed_loop import ClosedLoop, CloudFaults, TickRecord
from .metrics import INFEASIBLE_LIMIT, TrialMetrics, trial_metrics
from .pedestrians import Crowd
from .scenario import CBF_VARIANTS, Scenario, merge_mappings
from .user import user_wrench
from .world import World

__all__ = ["SIM_CONFIG", "TrialResult", "config_for", "route_for", "run_trial"]

#: What the simulator sets in the controller's configuration below the scenario's own
#: `config`: the force loop at 100 Hz (the robot runs 500 Hz; the standing force path is the
#: same at any rate and a trial runs five times faster), the compliance window kept at 0.2 s,
#: and no OSQP wall-clock limit (its iteration cap still holds), so results do not depend on
#: the machine's load.
SIM_CONFIG: Dict[str, Any] = {
    "estimator": {"dt": 0.01},
    "force": {"window": 20},
    "mpc": {"osqp_time_limit": 0.0},
}
TICK = 0.02
TARE_SECONDS = 1.0


def config_for(scenario: Scenario) -> GuideConfig:
    """The controller's configuration for a trial: the simulator's settings, then the
    scenario's `config`, then its functions (Table II) and CBF variant."""
    mapping = merge_mappings(SIM_CONFIG, scenario.config)
    mode, constraint = CBF_VARIANTS[scenario.cbf]
    mpc: Dict[str, Any] = {"cbf": mode if scenario.oa else "none", "cbf_constraint": constraint}
    if not scenario.fc:
        mpc["R"] = 0.0
    if not scenario.gn:
        mpc["Q"] = 0.0
        mpc["Q_terminal"] = 0.0
    mapping = merge_mappings(mapping, {"mpc": mpc})
    return GuideConfig.from_mapping(mapping)


def route_for(scenario: Scenario, config: GuideConfig) -> Optional[Route]:
    """The global route: the scenario's own, or A* on its map between start and goal; None when
    GN is off or there is no goal."""
    if not scenario.gn or (scenario.goal is None and scenario.route is None):
        return None
    if scenario.route is not None:
        return Route(np.array(scenario.route))
    m = scenario.map
    shape = (round(m.size[1] / m.resolution), round(m.size[0] / m.resolution))
    occupancy = World(statics=scenario.statics).occupancy(m.origin, m.resolution, shape)
    return plan_route(
        occupancy, m.origin, m.resolution, scenario.start[:2], scenario.goal, config.route
    )


@dataclass
class TrialResult:
    """A trial's identity, its metrics and (on request) its tick records."""

    scenario: str
    seed: int
    cbf: str
    metrics: TrialMetrics
    records: Optional[List[TickRecord]] = None
    route: Optional[np.ndarray] = None
    statics: Any = ()


def run_trial(
    scenario: Scenario,
    seed: int = 0,
    keep_records: bool = False,
    faults: Optional[CloudFaults] = None,
) -> TrialResult:
    """Run `scenario` drawn with `seed` (its CBF variant as given) to its end."""
    drawn = scenario.trial(seed)
    config = config_for(drawn)
    route = route_for(drawn, config)
    controller = GuideController(config, route=route)
    pushing = bool(drawn.pushes or drawn.intents)
    sensing = None
    if pushing:
        from .force_sensing import StandingMeasurements

        sensing = StandingMeasurements(config.estimator, seed=seed)
        # tare at start-up, nobody on the cane, as the robot does
        steps = round(TARE_SECONDS / TICK)
        per_tick = max(1, round(TICK / config.estimator.dt))
        for k in range(steps):
            t = (k - steps) * TICK
            joints = [sensing.measurement(np.zeros(6)) for _ in range(per_tick)]
            controller.step(t, drawn.start, joints=joints)
        controller.zero_force()
        controller.planner.reset()

    def wrench(t: float, pose: Any, user_velocity: np.ndarray) -> np.ndarray:
        return user_wrench(t, pose, user_velocity, drawn.pushes, drawn.intents)

    loop = ClosedLoop(
        World(statics=drawn.statics),
        controller,
        start=drawn.start,
        tick=TICK,
        faults=faults if faults is not None else CloudFaults(),
        seed=seed,
        crowd=Crowd(copy.deepcopy(list(drawn.agents))),
        wrench=wrench if pushing else None,
        force_sensing=sensing,
        force_period=config.estimator.dt,
        keep_plans=keep_records,
    )
    cause = "timeout"
    infeasible_since: Optional[float] = None
    steps = math.ceil(drawn.duration / TICK - 1e-9)
    for _ in range(steps):
        record = loop.step()
        if record.robot_clearance < 0.0:
            cause = "collision_robot"
            break
        if record.user_clearance < 0.0:
            cause = "collision_user"
            break
        if record.user_robot_gap < 0.0:
            cause = "collision_user_robot"
            break
        if record.status.infeasible:
            infeasible_since = record.t if infeasible_since is None else infeasible_since
            if record.t - infeasible_since > INFEASIBLE_LIMIT:
                cause = "infeasible"
                break
        else:
            infeasible_since = None
        if drawn.goal is not None:
            distance = math.hypot(record.pose[0] - drawn.goal[0], record.pose[1] - drawn.goal[1])
            if distance < drawn.goal_tolerance:
                cause = "goal"
                break
    metrics = trial_metrics(loop.records, cause, drawn.goal, TICK)
    return TrialResult(
        scenario=drawn.name,
        seed=seed,
        cbf=drawn.cbf,
        metrics=metrics,
        records=loop.records if keep_records else None,
        route=None if route is None else route.waypoints.copy(),
        statics=drawn.statics,
    )
