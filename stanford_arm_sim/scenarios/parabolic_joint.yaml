name: parabolic_joint
description: The earlier reading of Fig. 3.5 - a 1.2 s joint-space bang-bang (piecewise parabolic) move of all joints, with acceleration jumps at start, middle and end.
excites: large accelerations that jump at start, middle and end; smooth in between
duration: 1.6
start: [0.0, 0.6, 0.6]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: parabolic, duration: 1.2, to: [1.2, 1.2, 0.9]}
  - {type: hold, duration: 0.2}
