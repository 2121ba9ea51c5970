name: vsc_regulation_load
description: vsc_regulation with the unknown 5.4 kg cube (0.1 m side) grasped at t = 2 s (Fig. 5.12).
excites: a sudden change of link 3's mass and inertia while the joints slide on their lines
duration: 4.0
start_cartesian: [0.3, 0.5, 0.5]
initial_cartesian: [0.5, 0.2, 0.9]
segments:
  - {type: hold, duration: 4.0}
events:
  - {time: 2.0, type: grasp, mass: 5.4, side: 0.1}
