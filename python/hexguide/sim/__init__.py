"""Simulation: worlds of static shapes and moving pedestrians, the simulated LiDAR, the MuJoCo
hexapod with its controllers, and the force-sensing models."""

from __future__ import annotations

from .world import Box, Cylinder, Pedestrian, Shape, World, clustering_scene

__all__ = ["Box", "Cylinder", "Pedestrian", "Shape", "World", "clustering_scene"]
