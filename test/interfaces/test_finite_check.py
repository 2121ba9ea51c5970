"""A sample's messages from the wire: a non-finite value anywhere is refused, whatever its sign."""
from __future__ import annotations

import numpy as np
import pytest

from rclpy.serialization import serialize_message

from arm_interfaces.messages import check_sample_message, joint_state, read_trajectory, trajectory_msg

NAMES = ("joint_1", "joint_2", "joint_3")
T_NS = 12_340_000_000 + 7

@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_a_non_finite_value_from_the_wire_is_still_refused(bad):
    for field in range(3):
        values = [[0.0, 1e308, -0.0] for _ in range(3)]
        check_sample_message(joint_state(NAMES, T_NS, *values), NAMES)   # finite: taken
        values[field][1] = bad
        what = ("position", "velocity", "effort")[field]
        with pytest.raises(ValueError, match=f"joint state {what}: not finite"):
            check_sample_message(joint_state(NAMES, T_NS, *values), NAMES)
    rows = np.zeros((3, 4, 3))
    rows[2, 3, 2] = bad
    with pytest.raises(ValueError, match="reference trajectory accelerations: not finite"):
        read_trajectory(serialize_message(trajectory_msg(NAMES, 10_000_000, *rows)), NAMES, 10_000_000)
