"""Simulation of the robot's surroundings: worlds of static shapes and moving pedestrians."""

from __future__ import annotations

from .world import Box, Cylinder, Pedestrian, Shape, World, clustering_scene

__all__ = ["Box", "Cylinder", "Pedestrian", "Shape", "World", "clustering_scene"]
