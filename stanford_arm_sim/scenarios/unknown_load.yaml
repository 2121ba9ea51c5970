name: unknown_load
description: An unknown 5.4 kg cube (0.1 m side) is grasped at t = 0.6 s while the arm follows the effective-inertia trajectory of Fig. 3.7.a (Sec. 3.3.5, Fig. 3.9; OCR lines 3246-3250).
excites: a sudden change of link 3's mass and inertia, i.e. of every model parameter, in the middle of a motion whose effective inertia varies
duration: 1.2
start: [0.0, 0.3, 0.45]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  # Sec. 3.3.5: "while the manipulator is following the reference trajectories of Fig. 3.7.a, the
  # mass and inertia parameters of link 3 are suddenly changed to represent the grasping of a
  # 5.4 kg. cube at t = 0.6 seconds": the motion of effective_inertia.yaml.
  - {type: quintic, duration: 0.65, to: [0.6, 1.2, 0.65]}
  - {type: quartic, duration: 0.35, to: [0.75, 1.4, 0.75]}
events:
  - {time: 0.6, type: grasp, mass: 5.4, side: 0.1}
