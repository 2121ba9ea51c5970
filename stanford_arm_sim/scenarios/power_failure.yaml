name: power_failure
description: Smooth move with a power failure at t = 0.8 s, every joint torque zero for 4 samples (Sec. 3.4.1(d), OCR line 3403, and Table 3.1's "robustness to power failures"; the text shows no figure of it).
excites: a 40 ms loss of actuation mid-motion, then recovery
duration: 1.8
start: [0.0, 0.6, 0.6]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: quintic, duration: 1.2, to: [0.8, 1.0, 0.8]}
  - {type: hold, duration: 0.4}
events:
  - {time: 0.8, type: power_failure, samples: 4}
