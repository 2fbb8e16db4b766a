"""Writes the smoke suite's recorded inputs (run on the development machine, with the simulator):
`cloud.npy`, one 16-beam LiDAR scan of the clustering scene with the user and the cane behind the
robot (float32, body frame), and `joints.json`, ten joint samples of the MuJoCo hexapod under a
push (the robot's sensors at 500 Hz).

    PYTHONPATH=python python tests/smoke/make_inputs.py
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from hexguide.sim.force_sensing import RobotSensors
from hexguide.sim.hexapod import HexapodSim
from hexguide.sim.lidar import Lidar, LidarConfig
from hexguide.sim.user import CaneUser
from hexguide.sim.world import World, clustering_scene

HERE = Path(__file__).resolve().parent


def main() -> None:
    pose = (0.0, 0.0, 0.0)
    world = clustering_scene(0)
    visible = World(statics=tuple(world.shapes_at(0.0)) + CaneUser(pose).shapes(pose))
    lidar = Lidar(LidarConfig(n_beams=16, min_elevation_deg=-15.0, max_elevation_deg=15.0), seed=0)
    np.save(HERE / "cloud.npy", lidar.scan(visible, pose).astype(np.float32))
    sim = HexapodSim()
    sensors = RobotSensors(sim, seed=0)
    for _ in range(300):
        sim.step()
    sim.set_user_wrench([12.0, -4.0, 0.0, 0.0, 0.0, 1.5])
    samples = []
    for _ in range(10):
        sim.step()
        sim.step()
        z = sensors.read()
        samples.append(
            {f.name: np.asarray(getattr(z, f.name)).tolist() for f in dataclasses.fields(z)}
        )
    (HERE / "joints.json").write_text(json.dumps(samples, indent=1) + "\n")


if __name__ == "__main__":
    main()
