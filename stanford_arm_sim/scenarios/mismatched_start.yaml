name: mismatched_start
description: The plant starts 0.1 rad / 0.1 rad / 0.05 m away from the reference, which then moves smoothly.
excites: a large initial error that the controller must remove while tracking
duration: 1.5
start: [0.0, 0.6, 0.6]
initial_position: [0.1, 0.5, 0.65]
segments:
  - {type: quintic, duration: 1.2, to: [0.6, 0.9, 0.8]}
  - {type: hold, duration: 0.3}
