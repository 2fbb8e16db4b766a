"""Simulation: the MuJoCo hexapod, its controllers and the force-sensing models."""
