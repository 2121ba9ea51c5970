"""Control laws (PID, computed torque, MRAC ...), the in-process engine and the controller node."""
