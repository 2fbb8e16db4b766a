"""The guide robot's configuration: one typed tree for the robot, the user and cane, perception,
tracking, force, the planner, the route and the watchdogs.

Every default is written once, in the section that owns it: the stage sections are the stages'
own configuration classes. Where two stages need the same number, one section owns it and the
other is derived from it in the tree: the planner's velocity and acceleration limits come from
`robot`, its cane geometry (`s`, `hinge_offset`) from `user`, the compliance's sample period
from `estimator`.
Loading rejects a derived key with the path of the key that sets it. See docs/configuration.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, ClassVar, Dict, Mapping, Union

from .._validation import non_negative, positive
from ..force import EstimatorConfig, ForceConfig
from ..perception import BodyFilterConfig, PerceptionConfig
from ..planning import MPCConfig, RouteConfig
from ..planning.detour import DetourConfig
from ..replay import ReplayConfig
from ..tracking import TrackerConfig
from .config_tree import ConfigError, dump_yaml, from_mapping, load_yaml, to_mapping

__all__ = ["ConfigError", "GuideConfig", "RobotConfig", "WatchdogConfig"]


@dataclass(frozen=True)
class RobotConfig:
    """The robot's motion limits, which every command obeys (SI units).

    v_max : |vx| and |vy| limit (m/s).
    w_max : |wz| limit (rad/s).
    a_max : linear acceleration limit on vx and vy (m/s^2).
    alpha_max : yaw acceleration limit (rad/s^2).
    """

    v_max: float = MPCConfig.v_max
    w_max: float = MPCConfig.w_max
    a_max: float = 1.0
    alpha_max: float = 2.0

    def __post_init__(self) -> None:
        for name in ("v_max", "w_max", "a_max", "alpha_max"):
            positive(getattr(self, name), name)


@dataclass(frozen=True)
class WatchdogConfig:
    """When an input counts as stale, late or implausible (s, m, rad).

    cloud_slow_after : a cloud older than this starts to slow the robot: the speed limit falls
        linearly from full to zero at `cloud_stop_after`.
    cloud_stop_after : a cloud older than this stops the robot (also before the first cloud).
    cloud_max_latency : a cloud whose stamp is older than this when it arrives is dropped.
    pose_timeout : a pose whose stamp is older than this stops the robot.
    pose_jump_distance, pose_jump_angle : a pose that moves further than the robot can in the
        time since the last one, by more than these, is a jump: the robot stops and the local
        map and tracks are cleared.
    pose_settle : after a jump the pose must be plausible for this long before the robot moves.
    force_timeout : without a valid force sample for this long the compliance term is zero.
    max_tick : the longest step between ticks the acceleration limit is applied over; a longer
        gap (the loop stalled) is taken as this, so a late tick cannot jump the command.
    """

    cloud_slow_after: float = 0.3
    cloud_stop_after: float = 0.8
    cloud_max_latency: float = 0.5
    pose_timeout: float = 0.2
    pose_jump_distance: float = 0.3
    pose_jump_angle: float = 0.35
    pose_settle: float = 0.5
    force_timeout: float = 0.05
    max_tick: float = 0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            non_negative(getattr(self, f.name), f.name)
        if self.cloud_stop_after <= self.cloud_slow_after:
            raise ValueError(
                "cloud_stop_after must be > cloud_slow_after, got "
                f"{self.cloud_stop_after} and {self.cloud_slow_after}"
            )
        positive(self.max_tick, "max_tick")


@dataclass(frozen=True)
class GuideConfig:
    """The whole tree. `GuideConfig.from_yaml(path)` loads one; `hexguide config dump` prints
    the defaults; missing keys keep their defaults."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    user: BodyFilterConfig = field(default_factory=BodyFilterConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    tracking: TrackerConfig = field(default_factory=TrackerConfig)
    force: ForceConfig = field(default_factory=ForceConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    mpc: MPCConfig = field(default_factory=MPCConfig)
    route: RouteConfig = field(default_factory=RouteConfig)
    detour: DetourConfig = field(default_factory=DetourConfig)
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)

    #: Keys of a section that another section sets, with the path of the one that does.
    derived_fields: ClassVar[Dict[str, Dict[str, str]]] = {
        "mpc": {
            "v_max": "robot.v_max",
            "w_max": "robot.w_max",
            "a_max": "robot.a_max",
            "alpha_max": "robot.alpha_max",
            "s": "user.hinge_offset + user.cane_length",
            "hinge_offset": "user.hinge_offset",
        },
        "force": {"dt": "estimator.dt"},
    }

    def __post_init__(self) -> None:
        expected = {
            "robot": RobotConfig,
            "user": BodyFilterConfig,
            "perception": PerceptionConfig,
            "tracking": TrackerConfig,
            "force": ForceConfig,
            "estimator": EstimatorConfig,
            "mpc": MPCConfig,
            "route": RouteConfig,
            "detour": DetourConfig,
            "watchdog": WatchdogConfig,
            "replay": ReplayConfig,
        }
        for name, cls in expected.items():
            value = getattr(self, name)
            if not isinstance(value, cls):
                raise TypeError(f"{name} must be a {cls.__name__}, got {type(value).__name__}")
        for name, values in self._derived().items():
            section = getattr(self, name)
            defaults = expected[name]()
            for key, owner in self.derived_fields[name].items():
                given = getattr(section, key)
                if given != getattr(defaults, key) and given != values[key]:
                    raise ValueError(f"{name}.{key} is set by {owner}; got {given}")
            object.__setattr__(self, name, replace(section, **values))

    def _derived(self) -> Dict[str, Dict[str, Any]]:
        return {
            "mpc": {
                "v_max": self.robot.v_max,
                "w_max": self.robot.w_max,
                "a_max": self.robot.a_max,
                "alpha_max": self.robot.alpha_max,
                "s": self.user.hinge_offset + self.user.cane_length,
                "hinge_offset": self.user.hinge_offset,
            },
            "force": {"dt": self.estimator.dt},
        }

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> GuideConfig:
        """From nested dicts (YAML's shape); raises ConfigError naming the key's path."""
        return from_mapping(cls, data)

    @classmethod
    def from_yaml(cls, path: Union[str, Path]) -> GuideConfig:
        """From a YAML file; raises ConfigError naming the file and the key's path."""
        return load_yaml(cls, path)

    def to_mapping(self) -> Dict[str, Any]:
        """Nested dicts; derived keys are left out."""
        return to_mapping(self)

    def to_yaml(self) -> str:
        """YAML text that `from_yaml` reads back to an equal configuration."""
        return dump_yaml(self)
