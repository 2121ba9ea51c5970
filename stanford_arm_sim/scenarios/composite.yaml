name: composite
description: The 3.6 s composite task of Figs. 3.19-3.21 - mismatched start, coupling-rich motion, grasp at 2.4 s, effective-inertia-rich motion, power failure at 3.0 s.
excites: everything in turn - coupling (0.4-2.58 s), an unknown load (2.4 s), effective inertia (2.58-3.6 s), a 4-sample power failure (3.0 s)
duration: 3.6
start: [0.0, 0.9, 0.6]
initial_position: [0.05, 0.85, 0.63]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: quintic, duration: 0.2, to: [0.1, 1.0, 0.6]}
  - {type: cosine, duration: 2.18, amplitude: [0.25, 0.15, 0.08], cycles: [3, 3, 2]}
  - {type: cosine, duration: 1.02, amplitude: [0.3, 0.0, 0.15], cycles: [1, 0, 1]}
events:
  - {time: 2.4, type: grasp, mass: 5.4, side: 0.1}
  - {time: 3.0, type: power_failure, samples: 4}
