# Sliding-mode (variable structure) control of Chapter 5 (nn_controllers/vsc.py), one node
# per joint (ROS 2 --params-file format). Defaults: the line (5.12) with p = 5, c = 1 (the first
# fixed pair of Fig. 5.10), no boundary layer (as in the dissertation), the model-based a^p, b^p
# with computed torque's 10 % inertia error; the adaptive schedule of Sec. 5.3.2 with
# p_max = 20 and dt = 0.1 s (Fig. 5.5) and the share e = 80 % of the regulation runs.
# p_line = 1 is the small positive gain (5.10) allows with an exact model and no disturbance; where
# a load acts, (5.10) asks for more: the Chapter 5 study derives p_line per task and joint from the
# model and the text's 5.4 kg load (nn_controllers/vsc_bound.py) and passes it as an override.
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
    reach_gain: hold
    lam_per_slope: 0.5
    share: 0.8
    push_time: 0.1
    epsilon: 0.001
    max_lines: 50
    c_max: 20.0
    source: model
    nn_identifiers: ""
    identifier_inputs: all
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
    reach_gain: hold
    lam_per_slope: 0.5
    share: 0.8
    push_time: 0.1
    epsilon: 0.001
    max_lines: 50
    c_max: 20.0
    source: model
    nn_identifiers: ""
    identifier_inputs: all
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
    reach_gain: hold
    lam_per_slope: 0.5
    share: 0.8
    push_time: 0.1
    epsilon: 0.001
    max_lines: 50
    c_max: 20.0
    source: model
    nn_identifiers: ""
    identifier_inputs: all
    gain_source: law
    nn_weights: ""
    inertia_error: 0.1
    b_min: 0.001
