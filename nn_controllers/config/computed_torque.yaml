# Computed torque with the dissertation's gains (K_p = 100, K_v = 20) and a 10 %
# inertia error (Sec. 3.3.1, (3.19)). One node commands all joints.
arm_controller:
  ros__parameters:
    kp: 100.0
    kv: 20.0
    inertia_error: 0.1
    bias_model: reference
