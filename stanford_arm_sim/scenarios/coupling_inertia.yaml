name: coupling_inertia
description: Fast simultaneous oscillations of joints 1-3 with frequent reversals, driving the coupling inertias and Coriolis terms (Sec. 3.3, Fig. 3.8).
excites: rapidly varying off-diagonal inertia H12, H13 and velocity-product torques
duration: 1.7
start: [0.0, 0.8, 0.7]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: cosine, duration: 1.5, amplitude: [0.25, 0.15, 0.08], cycles: [2, 3, 2]}
