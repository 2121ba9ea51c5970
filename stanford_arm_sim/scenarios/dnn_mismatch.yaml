name: dnn_mismatch
description: The training reference of Sec. 4.5 tracked from a mismatched start - the arm begins 0.05 rad / 0.05 rad / 0.02 m away from it (the control run of Sec. 4.5).
excites: the removal of an initial error while the joints follow the reference the dnn controller was trained on ("after the first 0.2 s the joint outputs closely follow")
duration: 2.4
start: [0.0, 0.8, 0.7]
initial_position: [0.05, 0.75, 0.72]
# q_i = q0_i + sum_j a_ij sin(w_j t). The amplitudes obey a_i1 w_1 + a_i2 w_2 + a_i3 w_3 = 0
# (w = 10/3, 20/3, 10 rad/s, i.e. a_i1 + 2 a_i2 + 3 a_i3 = 0), so the reference starts at rest
# (here the arm starts away from it); the three joints get different mixtures so their motions are not collinear.
# The segment outlasts the 2.4 s run so that the look-ahead y_d(k+1) of the last sample is on
# the same smooth curve (a hold after it would make the velocity jump to zero there).
segments:
  - type: sines
    duration: 2.5
    angular_frequency: [3.3333333333333335, 6.666666666666667, 10.0]   # 10/3, 20/3, 10 rad/s
    amplitude:
      - [0.15, 0.15, -0.15]     # joint 1 (rad)
      - [0.1, -0.2, 0.1]        # joint 2 (rad)
      - [0.09, 0.0, -0.03]      # joint 3 (m)
