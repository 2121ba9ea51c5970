# Decentralized indirect adaptive control with dynamical networks (nn_controllers/dnn.py,
# Sec. 4.5), one node per joint (ROS 2 --params-file format). The delays m1..m6 (parameters, -1 by
# default) are then Table 4.1's for each joint; they must match the trained networks in the
# weights file (checked at start-up). On-line learning is off, as on the arm in the
# dissertation; switched on, keep normalized_lms (plain LMS diverges in closed loop:
# docs/chapter4_arm_report.md). The weights
# file is written by arm_train_dnn (empty: the bundled nn_controllers/config/dnn_weights.json).
joint_1_controller:
  ros__parameters:
    weights_file: ""
    network: dynamic
    online_learning: false
    psi_min: 0.0005
    position_gain: 34.0
joint_2_controller:
  ros__parameters:
    weights_file: ""
    network: dynamic
    online_learning: false
    psi_min: 0.0005
    position_gain: 34.0
joint_3_controller:
  ros__parameters:
    weights_file: ""
    network: dynamic
    online_learning: false
    psi_min: 0.0005
    position_gain: 34.0
