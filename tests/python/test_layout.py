"""The robot side never depends on the simulator: importing the package and making a controller
loads neither `hexguide.sim` nor MuJoCo nor matplotlib, and no robot-side module imports them."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import hexguide

PACKAGE = Path(hexguide.__file__).resolve().parent
# What sits beside the robot side and may use the simulator (replay runs offline, on a
# workstation, and writes the simulator's figures).
BESIDE = {"sim", "bench", "experiments", "demo.py", "cli.py", "replay.py"}
FORBIDDEN = ("hexguide.sim", "mujoco", "matplotlib")


def _robot_side_modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.relative_to(PACKAGE).parts[0] not in BESIDE:
            yield path


def _imported_names(path: Path):
    tree = ast.parse(path.read_text())
    package = ".".join(("hexguide", *path.relative_to(PACKAGE).parent.parts))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                yield ".".join(base + ([node.module] if node.module else []))
            else:
                yield node.module or ""


def test_no_robot_side_module_imports_the_simulator():
    offenders = []
    for path in _robot_side_modules():
        for name in _imported_names(path):
            if any(name == f or name.startswith(f + ".") for f in FORBIDDEN):
                if name == "mujoco" and path.name in ("robot_model.py", "dynamics_mujoco.py"):
                    continue  # the reference dynamics and the simulator's loader, on use
                offenders.append(f"{path.relative_to(PACKAGE)}: {name}")
    assert not offenders, offenders


def test_the_controller_runs_without_the_simulator_loaded():
    code = (
        "import sys, numpy as np, hexguide\n"
        "c = hexguide.GuideController(hexguide.GuideConfig())\n"
        "c.step(0.0, (0.0, 0.0, 0.0), cloud=np.zeros((10, 3), dtype=np.float32))\n"
        f"bad = [m for m in {FORBIDDEN!r} if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
