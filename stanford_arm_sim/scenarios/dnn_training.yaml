name: dnn_training
description: The 2.4 s training reference of Sec. 4.5 (Figs. 4.18-4.19) - per joint a sum of sin(10t/3), sin(20t/3) and sin(10t), 240 samples at T = 0.01 s, starting at rest.
excites: every joint at once over a decade of frequency (0.5 to 1.6 Hz), the range the identified joint models of the dnn controller are trained on
duration: 2.4
start: [0.0, 0.8, 0.7]
# q_i = q0_i + sum_j a_ij sin(w_j t). The amplitudes obey a_i1 w_1 + a_i2 w_2 + a_i3 w_3 = 0
# (w = 10/3, 20/3, 10 rad/s, i.e. a_i1 + 2 a_i2 + 3 a_i3 = 0), so the reference starts at rest
# where the arm is; the three joints get different mixtures so their motions are not collinear.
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
