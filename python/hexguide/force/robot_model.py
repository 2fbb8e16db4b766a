"""The robot's description as the on-board software knows it: the hexapod's model file and the
geometry the force estimator and the locomotion controller share.

The model (`models/hexguide.xml`) has a free base (6 DOF), six coxa-femur-tibia legs (18 motor
joints) and the guide cane on a spring-loaded yaw hinge at the rear (1 passive DOF): nv = 25.
The simulator builds its physics from the same file; it imports this module, never the reverse.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional, Tuple

import numpy as np

__all__ = [
    "COXA",
    "FEMUR",
    "FOOT_RADIUS",
    "HIPS",
    "HIP_YAW",
    "LEGS",
    "MODEL_PATH",
    "TIBIA",
    "TRIPODS",
    "load_model",
]

MODEL_PATH = Path(__file__).resolve().parent / "models" / "hexguide.xml"
LEGS: Tuple[str, ...] = ("LF", "LM", "LR", "RF", "RM", "RR")
# Hip positions (x, y) in the base frame and the yaw of each leg's outward axis, as in the model.
HIPS = np.array(
    [[0.18, 0.10], [0.0, 0.13], [-0.18, 0.10], [0.18, -0.10], [0.0, -0.13], [-0.18, -0.10]]
)
HIP_YAW = np.radians([45.0, 90.0, 135.0, -45.0, -90.0, -135.0])
COXA, FEMUR, TIBIA, FOOT_RADIUS = 0.05, 0.10, 0.15, 0.02
TRIPODS = ((0, 4, 2), (3, 1, 5))  # (LF, RM, LR) and (RF, LM, RR)


def load_model(path: Optional[Any] = None) -> Any:
    """The hexapod's MjModel (the shipped model unless `path` is given), for the simulator and
    the MuJoCo reference dynamics. MuJoCo is imported here, on use: the robot side runs on
    Pinocchio (`dynamics`) and imports without it.
    """
    import mujoco

    return mujoco.MjModel.from_xml_path(str(MODEL_PATH if path is None else path))
