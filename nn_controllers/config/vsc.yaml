# Sliding-mode (variable structure) control of Chapter 5 (nn_controllers/vsc.py), one node
# per joint (ROS 2 --params-file format). Defaults: the line (5.12) with p = 5, c = 1 (the first
# fixed pair of Fig. 5.10), no boundary layer (as in the dissertation), the model-based a^p, b^p
# with computed torque's 10 % inertia error; the adaptive schedule of Sec. 5.3.2 with
# p_max = 20 and dt = 0.1 s (Fig. 5.5) and the share e = 80 % of the regulation runs.
joint_1_controller:
  ros__parameters:
    surface: line
    p: 5.0
    c: 1.0
    lam: 5.0
    boundary_layer: 0.0
    adaptive: false
    p_max: 20.0
    p_line: 1.0
    share: 0.8
    push_time: 0.1
    epsilon: 0.001
    max_lines: 50
    c_max: 20.0
    source: model
    nn_identifiers: ""
    gain_source: law
    nn_weights: ""
    inertia_error: 0.1
    b_min: 0.001
joint_2_controller:
  ros__parameters:
    surface: line
    p: 5.0
    c: 1.0
    lam: 5.0
    boundary_layer: 0.0
    adaptive: false
    p_max: 20.0
    p_line: 1.0
    share: 0.8
    push_time: 0.1
    epsilon: 0.001
    max_lines: 50
    c_max: 20.0
    source: model
    nn_identifiers: ""
    gain_source: law
    nn_weights: ""
    inertia_error: 0.1
    b_min: 0.001
joint_3_controller:
  ros__parameters:
    surface: line
    p: 5.0
    c: 1.0
    lam: 5.0
    boundary_layer: 0.0
    adaptive: false
    p_max: 20.0
    p_line: 1.0
    share: 0.8
    push_time: 0.1
    epsilon: 0.001
    max_lines: 50
    c_max: 20.0
    source: model
    nn_identifiers: ""
    gain_source: law
    nn_weights: ""
    inertia_error: 0.1
    b_min: 0.001
