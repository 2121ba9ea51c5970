name: unknown_load_quintic
description: The earlier reading of Fig. 3.9 - an unknown 5.4 kg cube (0.1 m side) grasped at t = 0.6 s on a separate quintic move.
excites: a sudden change of link 3's mass and inertia, i.e. of every model parameter
duration: 1.8
start: [0.0, 0.6, 0.6]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: quintic, duration: 1.2, to: [0.8, 1.0, 0.8]}
  - {type: hold, duration: 0.4}
events:
  - {time: 0.6, type: grasp, mass: 5.4, side: 0.1}
