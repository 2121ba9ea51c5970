name: power_failure
description: Smooth move with a power failure at t = 0.8 s, every joint torque zero for 4 samples (Sec. 3.3, Fig. 3.10).
excites: a 40 ms loss of actuation mid-motion, then recovery
duration: 1.8
start: [0.0, 0.6, 0.6]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: quintic, duration: 1.2, to: [0.8, 1.0, 0.8]}
  - {type: hold, duration: 0.4}
events:
  - {time: 0.8, type: power_failure, samples: 4}
