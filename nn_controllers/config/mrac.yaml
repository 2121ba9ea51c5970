# Decentralized MRAC of Chapter 3 (nn_controllers/mrac.py), one node per joint
# (ROS 2 --params-file format). The values are the schema's defaults, chosen by
# measurement on the bundled scenarios (see the module docstring), the same on
# every joint. `mrac1`, `mrac2` and `mrac3` read this file too; `variant` is
# left out because it is what tells them apart (start on model 1, 2 or 3).
# F(0) = 10000 I and lambda = 0.98 are the dissertation's (Sec. 3.3.1). effort_limit: the
# URDF's effort limits (stanford_arm_sim/urdf.py), the drive rating the commanded estimator
# input is limited to (see estimator_input in nn_controllers/mrac.py).
joint_1_controller:
  ros__parameters:
    switch_mode: inherit
    position_gain: 34.0
    d1: 0.0
    d2: 0.0
    forgetting: 0.98
    initial_gain: 10000.0
    trace_ratio: 10.0
    b0_initial: 0.002
    a1_initial: 1.0
    b0_min: 0.0005
    b0_positive: true
    dither: false
    learning_time: 0.1
    learning_amplitude: 2.0
    estimator_input: commanded
    effort_limit: 200.0
joint_2_controller:
  ros__parameters:
    switch_mode: inherit
    position_gain: 34.0
    d1: 0.0
    d2: 0.0
    forgetting: 0.98
    initial_gain: 10000.0
    trace_ratio: 10.0
    b0_initial: 0.002
    a1_initial: 1.0
    b0_min: 0.0005
    b0_positive: true
    dither: false
    learning_time: 0.1
    learning_amplitude: 2.0
    estimator_input: commanded
    effort_limit: 200.0
joint_3_controller:
  ros__parameters:
    switch_mode: inherit
    position_gain: 34.0
    d1: 0.0
    d2: 0.0
    forgetting: 0.98
    initial_gain: 10000.0
    trace_ratio: 10.0
    b0_initial: 0.002
    a1_initial: 1.0
    b0_min: 0.0005
    b0_positive: true
    dither: false
    learning_time: 0.1
    learning_amplitude: 2.0
    estimator_input: commanded
    effort_limit: 400.0
