"""Simulation: the HSR-like robot, the action table, the four scenes and the gymnasium env."""
