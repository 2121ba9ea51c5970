name: parabolic
description: High-speed 1.2 s point-to-point motion of all joints, parabolic (bang-bang) profiles (Sec. 3.3, Fig. 3.5).
excites: large accelerations that jump at start, middle and end; smooth in between
duration: 1.6
start: [0.0, 0.6, 0.6]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: parabolic, duration: 1.2, to: [1.2, 1.2, 0.9]}
  - {type: hold, duration: 0.2}
