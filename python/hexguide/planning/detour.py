"""Leading the user round a static obstacle on the push line when the push is the only guide.

With force compliance and no route (FC and OA on, GN off: the paper's Q3), the FC-MPC tracks the
compliance velocity and its barriers stop the robot short of an obstacle on the push line. In
front of a flat face the barrier's gradient points straight back, so no sideways step lowers the
cost within the 2 s horizon and the robot stands there while the user keeps pushing (a barrier
deadlock; docs/mpc.md, "Local solutions"). A guide walks round instead, on the side nearest the
way the user wants to go.

`Detour` looks further than the horizon. Each cycle the static obstacles mark the cells of a grid
laid along the push (`spacing` wide, `lookahead` out to either side and twice that ahead) that lie
closer than `clearance`: the corridor the robot and the user behind it need. A turn of up to
`max_turn` either side of the push is clear when a leg along it, itself clear and at most
`lookahead` long, reaches a cell from which the push's own line is clear for `lookahead`: a
dog-leg round the obstacle. If the push's own line is clear the push is passed on unchanged;
otherwise its translational part is turned, at its own speed, by the smallest clear turn, on the
side chosen before unless the other side's turn is smaller by `hysteresis` (no dithering between
two gaps). Where no turn is clear the push is passed on unchanged and the barriers alone decide.
A robot already closer than `clearance` (passing close beside a box) counts a cell as blocked
only nearer than its own distance, so walking on along a face stays clear.

The turned push goes to the planner as its `v_tgt`; the user's own compliance velocity is still
what the status reports and what the compliance error is measured against. Moving obstacles are
left to the barriers: a gap in front of a pedestrian is not a gap a moment later.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Tuple

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .. import _validation as v

__all__ = ["Detour", "DetourConfig"]

# A robot already inside the clearance may come this much closer before a cell counts as
# closing in (cell centres against the robot's exact distance).
_CLOSING_TOLERANCE = 0.02


@dataclass(frozen=True)
class DetourConfig:
    """Where and how far the robot leads the user round static obstacles (SI units, rad).

    enabled : turn the push round obstacles (FC with OA and no route); off passes it unchanged.
    lookahead : the longest leg, and the length of clear line it must reach (m); beyond the
        planner's horizon at walking speed.
    margin : the corridor's half-width beyond the larger of the robot's and the user's safety
        distance (`mpc.d_safe_robot`, `mpc.d_safe_user`), m. The corridor is the robot's line,
        and the user, trailing on the cane, cuts inside every dog-leg's corner: the margin is
        the room for that cut.
    max_turn : the largest turn away from the push's direction (rad).
    turn_step : the spacing of the rays' turns (rad).
    spacing : the side of the grid's cells (m).
    min_speed : pushes slower than this (m/s) are passed on unchanged (standing, twisting).
    hysteresis : how much smaller (rad) a turn to the other side must be to switch sides.
    """

    enabled: bool = True
    lookahead: float = 2.5
    margin: float = 0.15
    max_turn: float = 1.5708
    turn_step: float = 0.0873
    spacing: float = 0.1
    min_speed: float = 0.05
    hysteresis: float = 0.6

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, (bool, np.bool_)):
            raise TypeError(f"enabled must be a bool, got {type(self.enabled).__name__}")
        object.__setattr__(self, "enabled", bool(self.enabled))
        for name in ("lookahead", "max_turn", "turn_step", "spacing"):
            object.__setattr__(self, name, v.positive(getattr(self, name), name))
        for name in ("margin", "min_speed", "hysteresis"):
            object.__setattr__(self, name, v.non_negative(getattr(self, name), name))
        if self.max_turn > math.pi:
            raise ValueError(f"max_turn must be <= pi, got {self.max_turn}")
        if self.lookahead / self.spacing > 1000 or self.max_turn / self.turn_step > 360:
            raise ValueError(
                "lookahead/spacing and max_turn/turn_step must stay below 1000 and 360 rays' "
                f"samples, got {self.lookahead / self.spacing:.0f} and "
                f"{self.max_turn / self.turn_step:.0f}"
            )


class Detour:
    """The push turned round static obstacles; keeps the side it chose between cycles."""

    def __init__(self, config: DetourConfig = DetourConfig()) -> None:
        if not isinstance(config, DetourConfig):
            raise TypeError(f"config must be a DetourConfig, got {type(config).__name__}")
        self.config = config
        half = math.floor(config.max_turn / config.turn_step + 1e-9)
        # from the rightmost turn to the leftmost, 0 in the middle: of two equal costs the first,
        # the turn to the right, wins
        self._turns = config.turn_step * np.arange(-half, half + 1, dtype=np.float64)
        samples = math.ceil(config.lookahead / config.spacing - 1e-9)
        self._along = config.spacing * np.arange(1, samples + 1, dtype=np.float64)
        self._along[-1] = config.lookahead
        self._side = 0
        self.turn = 0.0

    def reset(self) -> None:
        self._side = 0
        self.turn = 0.0

    def clear_turns(
        self,
        position: NDArray[np.float64],
        heading: float,
        statics: NDArray[np.float64],
        clearance: float,
    ) -> Tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """For each turn (K,) from `heading`, whether a leg along it, clear and at most
        `lookahead` long, reaches a point from which the push's own line is clear for
        `lookahead` (the turn 0: whether that line is clear from the robot)."""
        cfg = self.config
        res, n_leg = cfg.spacing, len(self._along)
        # the robot's own distance: the planner's barrier kernel with no safety distance
        h, _ = _core.mpc_cbf(
            states=np.array([[position[0], position[1], 0.0]]),
            ellipses=np.ascontiguousarray(statics[:, None, :]),
            d_safe=0.0,
            user=False,
            s=0.0,
            cane_angle=0.0,
            barrier="distance",
        )
        limit = min(clearance, float(h.min()) - _CLOSING_TOLERANCE)
        # cells (2 n_leg + 1, 2 n_leg + 1) of the push's frame, the robot at (n_leg, 0), the
        # push along +i, closer than the limit (cpp/src/detour_grid.cpp)
        blocked = _core.detour_blocked_cells(
            float(position[0]), float(position[1]), heading, res, n_leg, statics, limit
        )
        # free[j, i]: the push's line from cell (i, j) is clear for n_leg cells
        runs = np.concatenate(
            [np.zeros((blocked.shape[0], 1), np.int64), blocked.cumsum(axis=1)], axis=1
        )
        free = runs[:, n_leg:] - runs[:, : blocked.shape[1] - n_leg + 1] == 0
        t = np.concatenate([[0.0], self._along])
        i = np.rint(t[None, :] * np.cos(self._turns)[:, None] / res).astype(np.int64)
        j = np.rint(t[None, :] * np.sin(self._turns)[:, None] / res).astype(np.int64) + n_leg
        on_leg = ~np.logical_or.accumulate(blocked[j, i], axis=1)
        return self._turns, np.any(on_leg & free[j, np.minimum(i, free.shape[1] - 1)], axis=1)

    def steer(self, pose: Any, v_tgt: Any, statics: Any, clearance: float) -> NDArray[np.float64]:
        """The push `v_tgt` (3,) body frame, turned round `statics` (n, 5) ellipses for a robot at
        `pose` (3,) world frame, keeping `clearance` (m) to them. Sets `turn` (rad, + left)."""
        pose_ = v.real_array(pose, "pose", shape=(3,), allow_nonfinite=False)
        push = v.real_array(v_tgt, "v_tgt", shape=(3,), allow_nonfinite=False)
        ellipses = v.real_array(statics, "statics", shape=(None, 5), allow_nonfinite=False)
        v.non_negative(clearance, "clearance")
        speed = math.hypot(push[0], push[1])
        cfg = self.config
        if not cfg.enabled or speed < cfg.min_speed or ellipses.shape[0] == 0:
            self.reset()
            return push.copy()
        heading = float(pose_[2]) + math.atan2(push[1], push[0])
        turns, clear = self.clear_turns(pose_[:2], heading, ellipses, clearance)
        if clear[len(turns) // 2] or not clear.any():
            self.reset()
            return push.copy()
        cost = np.abs(turns) + np.where(
            (self._side != 0) & (np.sign(turns) != self._side), cfg.hysteresis, 0.0
        )
        cost[~clear] = np.inf
        best = int(np.argmin(cost))
        self.turn = float(turns[best])
        self._side = int(np.sign(self.turn))
        c, s = math.cos(self.turn), math.sin(self.turn)
        out = push.copy()
        out[0], out[1] = c * push[0] - s * push[1], s * push[0] + c * push[1]
        return out
