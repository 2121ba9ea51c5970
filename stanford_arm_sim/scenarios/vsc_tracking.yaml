name: vsc_tracking
description: The tracking task of Sec. 5.5 (Figs. 5.15-5.16) - a 2 s smooth motion begun with an initial mismatch of 0.05 rad, 0.05 rad, 0.02 m, the unknown 5.4 kg cube grasped at t = 0.6 s.
excites: reaching from a mismatched start, then a sudden change of link 3's mass and inertia in the sliding motion
duration: 2.0
start: [0.0, 0.6, 0.6]
initial_position: [0.05, 0.55, 0.62]
segments:
  - {type: quintic, duration: 1.6, to: [0.8, 1.0, 0.8]}
  - {type: hold, duration: 0.4}
events:
  - {time: 0.6, type: grasp, mass: 5.4, side: 0.1}
