"""The guide loop: `GuideController` owns the stages and their clocks and turns, once per control
tick, the robot's sensor data into one safe body-frame command.

Modules: `config` (the configuration tree `GuideConfig`), `config_tree` (its YAML and mapping
I/O), `status` (`GuideStatus`, `Drop`, `Watchdog`), `guide` (`GuideController`, the tick).
"""

from __future__ import annotations

from .config import ConfigError, GuideConfig, RobotConfig, WatchdogConfig
from .guide import GuideController
from .status import Drop, GuideStatus, Watchdog

__all__ = [
    "ConfigError",
    "Drop",
    "GuideConfig",
    "GuideController",
    "GuideStatus",
    "RobotConfig",
    "Watchdog",
    "WatchdogConfig",
]
