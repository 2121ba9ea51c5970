name: effective_inertia
description: Boom extends and retracts twice while the arm swings, so joint 1's effective inertia H11 ~ (q3 sin q2)^2 varies about threefold (Sec. 3.3, Fig. 3.7).
excites: variation of the diagonal (effective) inertia H11 along the motion
duration: 2.2
start: [0.0, 1.2, 0.45]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: cosine, duration: 2.0, amplitude: [0.5, 0.0, 0.3], cycles: [1, 0, 2]}
