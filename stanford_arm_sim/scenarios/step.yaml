name: step
description: Position step of every joint at t = 0.4 s through a critically damped reference model (Sec. 3.3, Fig. 3.6).
excites: an acceleration jump at 0.4 s followed by a smooth, fast approach
duration: 1.2
start: [0.0, 0.6, 0.6]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: step, duration: 1.0, to: [0.5, 0.9, 0.8], at: 0.2, natural_frequency: 15.0}
