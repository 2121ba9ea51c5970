"""Simulated Stanford arm: model, dynamics, scenarios and the ``arm_sim`` node."""
