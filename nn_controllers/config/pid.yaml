# PID gains per joint node (ROS 2 --params-file format). Chosen by measurement
# on the Chapter 3 scenarios (`arm_experiment --scenario all --controller pid`):
# about 23 rad/s closed-loop bandwidth on each joint's largest effective inertia
# (H11 reaches 4.7 kg m^2 in effective_inertia), with the integral sized to
# remove the gravity offset within ~0.2 s. Higher gains saturate on `step`.
joint_1_controller:
  ros__parameters:
    kp: 2500.0
    ki: 6000.0
    kd: 250.0
joint_2_controller:
  ros__parameters:
    kp: 2500.0
    ki: 6000.0
    kd: 250.0
joint_3_controller:
  ros__parameters:
    kp: 2500.0
    ki: 10000.0
    kd: 250.0
