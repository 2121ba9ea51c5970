name: effective_inertia
description: The boom tilts from near-vertical to horizontal and extends while joint 1 swings, so joint 1's effective inertia H11 varies by a factor of about 2.7 (1.8 to 4.7 kg m^2) (Sec. 3.3, Fig. 3.7).
excites: variation of the diagonal (effective) inertia H11 (the boom's 2.51 kg m^2 transverse inertia times sin^2 q2, plus m3 times the COM radius squared) while joint 1 accelerates
duration: 2.2
start: [0.0, 0.3, 0.45]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: cosine, duration: 2.0, amplitude: [0.4, 0.6, 0.3], cycles: [2, 1, 1]}
