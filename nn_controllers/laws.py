"""Imports every bundled control law so that each registers itself."""
from nn_controllers import computed_torque, mrac, pid  # noqa: F401
