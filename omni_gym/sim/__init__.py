"""Simulation: physics parameters, the traction kernel and the pymunk world."""
