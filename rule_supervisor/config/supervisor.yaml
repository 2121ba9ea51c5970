# Rule-based decision unit of Sec. 3.4.2 (rule_supervisor/rules.py), node `supervisor`
# (ROS 2 --params-file format). `mode` picks the supervisor type (rules; later classifier).
# Per joint: Y_0, S_0 and m_1..m_5 of Rules 1-5, and this project's readings of what the
# scan leaves open (see the docstring of rule_supervisor/rules.py):
#   acc_jump  Rule 2: least jump |y''_d(k+1) - y''_d(k)| of a sign change that is a
#             discontinuity (rad/s^2; m/s^2 on the prismatic joint 3)
#   acc_floor, s_floor  floors of the denominators of y* and s* (Rule 4)
#   m_load    samples of control 1 after the load status changes (Table 3.1)
#   m_param, eps_max, b0_jump, a1_jump, settle  Table 3.1's "discontinuities in model
#             parameters" (a threshold of 0 switches that test off)
#
# How the values were chosen (composite scenario, mrac starting on variant 2, T = 0.01 s;
# RMS end-effector error over the whole run / after 0.4 s, mm; mrac1 alone 4.417 / 1.127,
# mrac2 alone 4.450 / 1.280):
# * joint 1: Y_0, S_0, m_1..m_5 are the seed's values (Sec. 3.4.2).
# * joints 2 and 3 use the same Y_0, S_0, m_1..m_5: over S_0 in {1.2, 1.5, 1.8, 2.5, 4},
#   Y_0 in {1.5, 3.8, 10} and s_floor in {0.001 .. 0.02}, S_0 = 1.5 .. 2.5 with any Y_0 gives
#   the same run to 0.001 mm (4.377 / 0.957), Rule 4 switched off is worse (joint 2 4.388 /
#   1.014, joint 3 4.380 / 0.969); S_0 = 1.2 was 0.002 mm better on composite but doubled
#   the error on effective_inertia (0.22 -> 0.43 mm), so the plateau value was kept.
# * acc_jump lies between the largest smooth sign change of y''_d on the bundled motions
#   (3.84 rad/s^2 per sample, the preamble's bumps; 1.92 m/s^2 on joint 3) and composite's
#   jump at 0.4 s (25.1 and 17.6 rad/s^2 on joints 1 and 2). Joint 3's acceleration
#   thresholds are half joint 1's: its reference accelerations are half as large.
# * s_floor, acc_floor: the run moves by <= 0.001 mm over s_floor 0.001 .. 0.005 (all
#   joints; 0.01 gives 4.382 / 0.984) and acc_floor 0.5 .. 2 (joint 3 at 1.0: 4.377 / 0.957).
# * With these values: 4.378 / 0.962 mm, below both fixed controls.
# * m_load = 18 samples: control 1 from the grasp at 2.4 s to 2.58 s, as in Fig. 3.20.
# * The parameter-discontinuity tests are off (0): under the rule base the estimates of the
#   undisturbed motion (0.4-2.4 s) jump by as much in one sample (b^_0 up to 106 %, a^_1 up
#   to 0.08, |eps| up to 0.05 on joint 3) as at the grasp and the power failure, which the
#   load rule and Rule 3 already cover; every threshold tried (1.5-3 x the largest value of
#   the fixed-control runs) fired mostly on estimator transients of undisturbed motion.
supervisor:
  ros__parameters:
    mode: rules
    joint_1:
      y0: 3.8
      s0: 1.8
      m1: 5
      m2: 18
      m3: 12
      m4: 3
      m5: 3
      acc_jump: 5.0
      acc_floor: 1.0
      s_floor: 0.005
      m_load: 18
      m_param: 12
      eps_max: 0.0
      b0_jump: 0.0
      a1_jump: 0.0
      settle: 10
    joint_2:
      y0: 3.8
      s0: 1.8
      m1: 5
      m2: 18
      m3: 12
      m4: 3
      m5: 3
      acc_jump: 5.0
      acc_floor: 1.0
      s_floor: 0.005
      m_load: 18
      m_param: 12
      eps_max: 0.0
      b0_jump: 0.0
      a1_jump: 0.0
      settle: 10
    joint_3:
      y0: 3.8
      s0: 1.8
      m1: 5
      m2: 18
      m3: 12
      m4: 3
      m5: 3
      acc_jump: 2.5
      acc_floor: 0.5
      s_floor: 0.005
      m_load: 18
      m_param: 12
      eps_max: 0.0
      b0_jump: 0.0
      a1_jump: 0.0
      settle: 10
