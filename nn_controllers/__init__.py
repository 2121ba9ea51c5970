"""Control laws (PID, computed torque, MRAC, dnn, VSC), their parameter schemas and registry, and the controller node."""
