"""Scenario files: the data that defines a simulated trial, in YAML.

A scenario holds the static shapes with heights, the moving agents, the global map with the
start and the goal, the user's intent, which of FC / GN / OA are on and the CBF variant, the
controller's configuration overrides, and randomisation ranges so that one file gives many
seeded trials. Built-in scenarios live in `scenarios/` (installed as `hexguide/scenarios/`); any
other file is given by path. Every error names the file, the key's path and the problem. The
schema is documented in docs/simulation.md.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ..controller.config import GuideConfig
from ..controller.config_tree import ConfigError
from .pedestrians import Agent
from .user import Intent, Push
from .world import Box, Cylinder, Prism, Shape, polygon_prisms

__all__ = [
    "CBF_VARIANTS",
    "Scenario",
    "ScenarioError",
    "builtin_scenarios",
    "config_overrides",
    "load_scenario",
    "scenario_from_mapping",
]

#: The four variants of the paper's Tables III and IV: (cbf mode, constraint).
CBF_VARIANTS: Dict[str, Tuple[str, str]] = {
    "robot-soft": ("robot", "soft"),
    "robot-hard": ("robot", "hard"),
    "robot-user-soft": ("robot_user", "soft"),
    "robot-user-hard": ("robot_user", "hard"),
}


class ScenarioError(ConfigError):
    """A scenario file that cannot be used; the message names the file, the key and why."""


def _scenario_dirs() -> List[Path]:
    here = Path(__file__).resolve()
    return [here.parents[1] / "scenarios", here.parents[3] / "scenarios"]


def builtin_scenarios() -> Dict[str, Path]:
    """The built-in scenario names and their files."""
    found: Dict[str, Path] = {}
    for folder in _scenario_dirs():
        if folder.is_dir():
            for path in sorted(folder.glob("*.yaml")):
                found.setdefault(path.stem, path)
    return found


def merge_mappings(base: Mapping[str, Any], extra: Mapping[str, Any]) -> Dict[str, Any]:
    """`base` with `extra` merged in, nested mappings key by key; neither is changed."""
    out = copy.deepcopy(dict(base))
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_mappings(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _yaml_11_number(value: Any) -> Any:
    """`1e5` and `-2E-3` as numbers: YAML 1.1 reads an exponent without a dot as a string,
    which on a command line is never what is meant."""
    if isinstance(value, str) and re.fullmatch(r"[-+]?\d+(\.\d*)?[eE][-+]?\d+", value.strip()):
        return float(value)
    if isinstance(value, list):
        return [_yaml_11_number(item) for item in value]
    return value


def config_overrides(assignments: Sequence[str]) -> Dict[str, Any]:
    """The nested configuration mapping of `KEY=VALUE` assignments, KEY a dotted path in the
    configuration tree (``mpc.barrier=paper``), VALUE read as YAML (``mpc.S=[0.2, 0.2, 0.2]``).
    The keys are checked when the scenario is built from them, with the scenario's messages."""
    import yaml

    out: Dict[str, Any] = {}
    for assignment in assignments:
        if not isinstance(assignment, str) or "=" not in assignment:
            raise ValueError(f"assignments: expected KEY=VALUE, got {assignment!r}")
        key, text = assignment.split("=", 1)
        parts = key.strip().split(".")
        if not all(parts):
            raise ValueError(f"assignments: bad key {key!r} in {assignment!r}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise ValueError(f"assignments: {key}: the value is not YAML: {error}") from None
        value = _yaml_11_number(value)
        nested: Any = value
        for part in reversed(parts):
            nested = {part: nested}
        out = merge_mappings(out, nested)
    return out


# ---------------------------------------------------------------------- typed reading
class _Reader:
    """Reads one mapping, naming every key by its full path in errors."""

    def __init__(self, data: Any, path: str, allowed: Sequence[str]) -> None:
        if not isinstance(data, Mapping):
            raise ScenarioError(
                f"{path or 'scenario'}: must be a mapping, got {type(data).__name__}"
            )
        unknown = [k for k in data if k not in allowed]
        if unknown:
            raise ScenarioError(
                f"{_join(path, str(unknown[0]))}: unknown key; expected one of {', '.join(allowed)}"
            )
        self.data = data
        self.path = path

    def at(self, key: str) -> str:
        return _join(self.path, key)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = None) -> Any:
        return self.data.get(key, default)

    def number(
        self,
        key: str,
        default: Optional[float] = None,
        low: float = -math.inf,
        high: float = math.inf,
        low_open: bool = False,
    ) -> float:
        if key not in self.data:
            if default is None:
                raise ScenarioError(f"{self.at(key)}: missing (a number is required)")
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{self.at(key)}: must be a number, got {value!r}")
        value = float(value)
        if math.isnan(value) or value < low or value > high or (low_open and value <= low):
            bound = f"{'>' if low_open else '>='} {low}" if value <= low else f"<= {high}"
            raise ScenarioError(f"{self.at(key)}: must be {bound}, got {value}")
        return value

    def vector(
        self, key: str, size: int, default: Optional[Sequence[float]] = None
    ) -> Tuple[float, ...]:
        if key not in self.data:
            if default is None:
                raise ScenarioError(f"{self.at(key)}: missing (a list of {size} numbers)")
            return tuple(float(x) for x in default)
        return _vector(self.data[key], size, self.at(key))

    def boolean(self, key: str, default: bool) -> bool:
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise ScenarioError(f"{self.at(key)}: must be true or false, got {value!r}")
        return value

    def text(self, key: str, default: Optional[str] = None, choices: Sequence[str] = ()) -> str:
        value = self.data.get(key, default)
        if value is None:
            raise ScenarioError(f"{self.at(key)}: missing (a string)")
        if not isinstance(value, str):
            raise ScenarioError(f"{self.at(key)}: must be a string, got {value!r}")
        if choices and value not in choices:
            raise ScenarioError(
                f"{self.at(key)}: must be one of {', '.join(choices)}, got {value!r}"
            )
        return value

    def items(self, key: str) -> List[Any]:
        value = self.data.get(key, [])
        if value is None:
            return []
        if not isinstance(value, list):
            raise ScenarioError(f"{self.at(key)}: must be a list, got {type(value).__name__}")
        return value


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _vector(value: Any, size: int, where: str) -> Tuple[float, ...]:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != size
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
        or not all(math.isfinite(float(x)) for x in value)
    ):
        raise ScenarioError(f"{where}: must be a list of {size} finite numbers, got {value!r}")
    return tuple(float(x) for x in value)


def _points(value: Any, where: str, minimum: int) -> Tuple[Tuple[float, float], ...]:
    if not isinstance(value, list) or len(value) < minimum:
        raise ScenarioError(f"{where}: must be a list of at least {minimum} [x, y] points")
    return tuple(_vector(p, 2, f"{where}[{i}]") for i, p in enumerate(value))  # type: ignore[misc]


# ---------------------------------------------------------------------- the scenario
@dataclass(frozen=True)
class MapSpec:
    """The global map the route is planned on: the static shapes rasterised over the rectangle
    `origin` (x0, y0) to `origin + size` at `resolution`."""

    origin: Tuple[float, float]
    size: Tuple[float, float]
    resolution: float = 0.1


@dataclass(frozen=True)
class Scenario:
    """One trial's definition, after randomisation (see `load_scenario` / `Scenario.trial`)."""

    name: str
    description: str
    duration: float
    start: Tuple[float, float, float]
    goal: Optional[Tuple[float, float]]
    goal_tolerance: float
    map: MapSpec
    route: Optional[Tuple[Tuple[float, float], ...]]
    statics: Tuple[Shape, ...]
    agents: Tuple[Agent, ...]
    pushes: Tuple[Push, ...]
    intents: Tuple[Intent, ...]
    fc: bool
    gn: bool
    oa: bool
    cbf: str
    config: Mapping[str, Any]
    source: str = ""
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def with_cbf(self, variant: str) -> Scenario:
        if variant not in CBF_VARIANTS:
            raise ValueError(f"cbf must be one of {', '.join(CBF_VARIANTS)}, got {variant!r}")
        raw = copy.deepcopy(dict(self.raw))
        raw["cbf"] = variant
        return scenario_from_mapping(raw, self.source, seed=None)

    def with_config(self, overrides: Mapping[str, Any]) -> Scenario:
        """The scenario with `overrides` merged into its `config` (GuideConfig sections)."""
        raw = copy.deepcopy(dict(self.raw))
        raw["config"] = merge_mappings(raw.get("config") or {}, overrides)
        return scenario_from_mapping(raw, self.source, seed=None)

    def trial(self, seed: int) -> Scenario:
        """The scenario with its randomisation drawn by `seed` (reproducible)."""
        return scenario_from_mapping(copy.deepcopy(dict(self.raw)), self.source, seed=seed)


_TOP = (
    "name",
    "description",
    "duration",
    "start",
    "goal",
    "goal_tolerance",
    "map",
    "route",
    "statics",
    "agents",
    "user",
    "functions",
    "cbf",
    "config",
    "randomise",
)


def _shape(item: Any, where: str) -> List[Shape]:
    if not isinstance(item, Mapping) or len(item) != 1:
        raise ScenarioError(
            f"{where}: must be one of box, cylinder, wall, curb, polygon with its fields"
        )
    ((kind, body),) = item.items()
    at = _join(where, str(kind))
    if kind == "box":
        r = _Reader(body, at, ("center", "size", "yaw", "height"))
        size = r.vector("size", 2)
        if min(size) <= 0:
            raise ScenarioError(f"{r.at('size')}: must be > 0, got {list(size)}")
        return [
            Box(
                r.vector("center", 2),
                size,
                r.number("yaw", 0.0),
                r.number("height", 1.0, 0.0, low_open=True),
            )
        ]  # type: ignore[arg-type]
    if kind == "cylinder":
        r = _Reader(body, at, ("center", "radius", "height"))
        return [
            Cylinder(
                r.vector("center", 2),
                r.number("radius", None, 0.0, low_open=True),
                r.number("height", 1.0, 0.0, low_open=True),
            )
        ]  # type: ignore[arg-type]
    if kind in ("wall", "curb"):
        width_key = "thickness" if kind == "wall" else "width"
        r = _Reader(body, at, ("from", "to", width_key, "height"))
        a, b = np.array(r.vector("from", 2)), np.array(r.vector("to", 2))
        length = float(np.hypot(*(b - a)))
        if length <= 0:
            raise ScenarioError(f"{at}: from and to must differ")
        width = r.number(width_key, 0.2 if kind == "wall" else 0.3, 0.0, low_open=True)
        height = r.number("height", 2.0 if kind == "wall" else 0.15, 0.0, low_open=True)
        mid = 0.5 * (a + b)
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        return [Box((float(mid[0]), float(mid[1])), (length, width), yaw, height)]
    if kind == "polygon":
        r = _Reader(body, at, ("points", "height"))
        points = _points(r.raw("points"), r.at("points"), 3)
        try:
            return list(polygon_prisms(points, r.number("height", 1.0, 0.0, low_open=True)))
        except ValueError as error:
            raise ScenarioError(f"{r.at('points')}: {error}") from None
    raise ScenarioError(
        f"{where}: unknown shape {kind!r}; expected box, cylinder, wall, curb, polygon"
    )


_AGENT_KEYS = (
    "kind",
    "start",
    "velocity",
    "waypoints",
    "toward",
    "speed",
    "radius",
    "height",
    "start_time",
    "reactive",
    "loop",
)
_KINDS = ("pedestrian", "bike", "cart", "runner", "stroller", "vehicle")


def _agent(item: Any, where: str) -> Agent:
    r = _Reader(item, where, _AGENT_KEYS)
    start = r.vector("start", 2)
    speed = r.number("speed", 1.0, 0.0)
    motions = [k for k in ("velocity", "waypoints", "toward") if r.has(k)]
    if len(motions) > 1:
        raise ScenarioError(f"{where}: give one of velocity, waypoints, toward, not {motions}")
    velocity: Optional[Tuple[float, float]] = None
    waypoints: Tuple[Tuple[float, float], ...] = ()
    if r.has("velocity"):
        velocity = r.vector("velocity", 2)  # type: ignore[assignment]
        speed = float(np.hypot(*velocity))
    elif r.has("waypoints"):
        waypoints = _points(r.raw("waypoints"), r.at("waypoints"), 1)
    elif r.has("toward"):
        target = r.vector("toward", 2)
        dx, dy = target[0] - start[0], target[1] - start[1]
        norm = math.hypot(dx, dy)
        if norm == 0:
            raise ScenarioError(f"{r.at('toward')}: must differ from start")
        velocity = (speed * dx / norm, speed * dy / norm)
    else:
        raise ScenarioError(f"{where}: missing its motion: velocity, waypoints or toward")
    return Agent(
        start=start,  # type: ignore[arg-type]
        radius=r.number("radius", 0.25, 0.0, low_open=True),
        height=r.number("height", 1.7, 0.0, low_open=True),
        speed=speed,
        waypoints=waypoints,
        velocity=velocity,
        start_time=r.number("start_time", 0.0, 0.0),
        reactive=r.boolean("reactive", False),
        loop=r.boolean("loop", False),
        kind=r.text("kind", "pedestrian", _KINDS),
    )


def _user(data: Any, where: str) -> Tuple[Tuple[Push, ...], Tuple[Intent, ...]]:
    if data is None:
        return (), ()
    r = _Reader(data, where, ("pushes", "intents"))
    pushes = []
    for i, item in enumerate(r.items("pushes")):
        p = _Reader(item, f"{r.at('pushes')}[{i}]", ("t0", "t1", "force", "twist", "ramp"))
        t0 = p.number("t0", None, 0.0)
        t1 = p.number("t1", None, t0, low_open=True)
        pushes.append(
            Push(
                t0,
                t1,
                p.vector("force", 2, (0.0, 0.0)),
                p.number("twist", 0.0),
                p.number("ramp", 0.3, 0.0),
            )  # type: ignore[arg-type]
        )
    intents = []
    for i, item in enumerate(r.items("intents")):
        p = _Reader(
            item,
            f"{r.at('intents')}[{i}]",
            ("heading", "speed", "t0", "t1", "gain", "max_force", "twist_gain", "max_twist"),
        )
        intents.append(
            Intent(
                heading=p.number("heading"),
                speed=p.number("speed", None, 0.0),
                t0=p.number("t0", 0.0, 0.0),
                t1=p.number("t1", math.inf, 0.0),
                gain=p.number("gain", 60.0, 0.0),
                max_force=p.number("max_force", 30.0, 0.0),
                twist_gain=p.number("twist_gain", 4.0, 0.0),
                max_twist=p.number("max_twist", 3.0, 0.0),
            )
        )
    return tuple(pushes), tuple(intents)


def _randomise(data: Dict[str, Any], spec: Any, rng: np.random.Generator, where: str) -> None:
    """Draw each `randomise` entry into `data`: `{key: path, offset: [lo, hi]}` adds a uniform
    offset to the number (or to every component, or per component with [[lo, hi], ...]) at the
    dotted path (list indices as numbers); `{key: path, choice: [...]}` picks one value;
    `{crowd: {...}}` adds generated agents (see docs/simulation.md)."""
    if spec is None:
        return
    if not isinstance(spec, list):
        raise ScenarioError(f"{where}: must be a list")
    for i, entry in enumerate(spec):
        at = f"{where}[{i}]"
        if isinstance(entry, Mapping) and "crowd" in entry:
            _crowd(data, entry["crowd"], rng, f"{at}.crowd")
            continue
        r = _Reader(entry, at, ("key", "offset", "choice"))
        key = r.text("key")
        parent, last = _locate(data, key, r.at("key"))
        if r.has("offset") == r.has("choice"):
            raise ScenarioError(f"{at}: give one of offset or choice")
        if r.has("choice"):
            options = r.items("choice")
            if not options:
                raise ScenarioError(f"{r.at('choice')}: must not be empty")
            parent[last] = copy.deepcopy(options[int(rng.integers(len(options)))])
            continue
        offset = r.raw("offset")
        value = parent[last]
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            lo, hi = _vector(offset, 2, r.at("offset"))
            parent[last] = float(value) + float(rng.uniform(lo, hi))
        elif isinstance(value, list):
            ranges = offset if offset and isinstance(offset[0], list) else [offset] * len(value)
            if len(ranges) != len(value):
                raise ScenarioError(f"{r.at('offset')}: needs one [lo, hi] per component")
            parent[last] = [
                float(v) + float(rng.uniform(*_vector(rg, 2, r.at("offset"))))
                for v, rg in zip(value, ranges)
            ]
        else:
            raise ScenarioError(f"{r.at('key')}: {key} is not a number or a list of numbers")


def _locate(data: Any, key: str, where: str) -> Tuple[Any, Any]:
    parts: List[Any] = [int(p) if p.isdigit() else p for p in key.split(".")]
    node = data
    for part in parts[:-1]:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            raise ScenarioError(f"{where}: {key} does not exist in the scenario") from None
    last = parts[-1]
    try:
        node[last]
    except (KeyError, IndexError, TypeError):
        raise ScenarioError(f"{where}: {key} does not exist in the scenario") from None
    return node, last


def _crowd(data: Dict[str, Any], spec: Any, rng: np.random.Generator, where: str) -> None:
    """Agents crossing a region: `count: [lo, hi]`, `region: [x0, y0, x1, y1]` they walk
    across (from one long side to the other), `speed: [lo, hi]`, `reactive: fraction`,
    `start_time: [lo, hi]`."""
    r = _Reader(spec, where, ("count", "region", "speed", "reactive", "start_time", "radius"))
    lo, hi = r.vector("count", 2)
    x0, y0, x1, y1 = r.vector("region", 4)
    s_lo, s_hi = r.vector("speed", 2, (0.5, 1.5))
    t_lo, t_hi = r.vector("start_time", 2, (0.0, 10.0))
    fraction = r.number("reactive", 0.5, 0.0, 1.0)
    radius = r.number("radius", 0.25, 0.0, low_open=True)
    agents = data.setdefault("agents", [])
    for _ in range(int(rng.integers(int(lo), int(hi) + 1))):
        x_start, x_end = rng.uniform(x0, x1, 2)
        going_up = bool(rng.random() < 0.5)
        a = [float(x_start), y0 if going_up else y1]
        b = [float(x_end), y1 if going_up else y0]
        agents.append(
            {
                "start": a,
                "waypoints": [b],
                "speed": float(rng.uniform(s_lo, s_hi)),
                "radius": radius,
                "start_time": float(rng.uniform(t_lo, t_hi)),
                "reactive": bool(rng.random() < fraction),
            }
        )


def scenario_from_mapping(
    data: Mapping[str, Any], source: str = "", seed: Optional[int] = 0
) -> Scenario:
    """A Scenario from the YAML's mapping; `seed` draws its randomisation (None: none)."""
    prefix = f"{source}: " if source else ""
    try:
        raw = copy.deepcopy(dict(data)) if isinstance(data, Mapping) else data
        drawn = copy.deepcopy(raw)
        if isinstance(drawn, dict) and seed is not None:
            randomise = drawn.pop("randomise", None)
            _randomise(drawn, randomise, np.random.default_rng(seed), "randomise")
        elif isinstance(drawn, dict):
            drawn.pop("randomise", None)
        return _build(drawn, raw, source)
    except ScenarioError as error:
        raise ScenarioError(f"{prefix}{error}") from None


def _build(data: Any, raw: Any, source: str) -> Scenario:
    r = _Reader(data, "", _TOP)
    m = _Reader(r.raw("map", {}), "map", ("origin", "size", "resolution"))
    map_spec = MapSpec(
        m.vector("origin", 2, (-10.0, -10.0)),  # type: ignore[arg-type]
        m.vector("size", 2, (20.0, 20.0)),  # type: ignore[arg-type]
        m.number("resolution", 0.1, 0.0, low_open=True),
    )
    statics: List[Shape] = []
    for i, item in enumerate(r.items("statics")):
        statics.extend(_shape(item, f"statics[{i}]"))
    agents = tuple(_agent(item, f"agents[{i}]") for i, item in enumerate(r.items("agents")))
    pushes, intents = _user(r.raw("user"), "user")
    f = _Reader(r.raw("functions", {}), "functions", ("fc", "gn", "oa"))
    start = r.vector("start", 3)
    goal = r.vector("goal", 2) if r.raw("goal") is not None else None
    route = _points(r.raw("route"), "route", 2) if r.raw("route") is not None else None
    config = r.raw("config", {}) or {}
    if not isinstance(config, Mapping):
        raise ScenarioError("config: must be a mapping of GuideConfig sections")
    try:
        # checked here, so that a bad key fails when the file is read, not in a worker's trial
        GuideConfig.from_mapping(config)
    except (ConfigError, ValueError, TypeError) as error:
        raise ScenarioError(f"config: {error}") from None
    scenario = Scenario(
        name=r.text("name", Path(source).stem if source else "scenario"),
        description=r.text("description", ""),
        duration=r.number("duration", None, 0.0, low_open=True),
        start=start,  # type: ignore[arg-type]
        goal=goal,  # type: ignore[arg-type]
        goal_tolerance=r.number("goal_tolerance", 0.5, 0.0, low_open=True),
        map=map_spec,
        route=route,
        statics=tuple(statics),
        agents=agents,
        pushes=pushes,
        intents=intents,
        fc=f.boolean("fc", True),
        gn=f.boolean("gn", True),
        oa=f.boolean("oa", True),
        cbf=r.text("cbf", "robot-user-soft", tuple(CBF_VARIANTS)),
        config=config,
        source=source,
        raw=raw,
    )
    _check_start(scenario)
    return scenario


def _check_start(scenario: Scenario) -> None:
    """The robot and the user must start clear of every static shape."""
    x, y, theta = scenario.start
    back = 0.9
    user = (x - back * math.cos(theta), y - back * math.sin(theta))
    for i, shape in enumerate(scenario.statics):
        for who, point, radius in (("robot", (x, y), 0.3), ("user", user, 0.25)):
            if shape.distance(*point) < radius:
                raise ScenarioError(
                    f"start: the {who} at ({point[0]:.2f}, {point[1]:.2f}) starts inside "
                    f"static shape {i} ({type(shape).__name__})"
                )
    if scenario.goal is not None:
        for i, shape in enumerate(scenario.statics):
            if shape.distance(*scenario.goal) < 0.3:
                raise ScenarioError(f"goal: lies inside static shape {i} ({type(shape).__name__})")


def load_scenario(name_or_path: Union[str, Path], seed: Optional[int] = 0) -> Scenario:
    """A built-in scenario by name, or a YAML file by path, with its randomisation drawn by
    `seed` (None: the file's nominal values)."""
    import yaml

    text_name = str(name_or_path)
    builtin = builtin_scenarios()
    path = builtin[text_name] if text_name in builtin else Path(text_name)
    if not path.is_file():
        names = ", ".join(sorted(builtin))
        raise ScenarioError(f"{text_name}: no such scenario file or built-in name ({names})")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ScenarioError(f"{path}: not valid YAML: {error}") from None
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{path}: must be a mapping of scenario keys")
    return scenario_from_mapping(data, str(path), seed)


__all__ += ["MapSpec", "Prism"]
