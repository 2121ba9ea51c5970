name: parabolic
description: The end effector tracks a parabola in the base frame, 1.2 s rest to rest, mapped into the joints by closed-form inverse kinematics (Sec. 3.3.2, Fig. 3.5; OCR lines 3095-3099).
excites: large joint displacements and velocities (joint 1 up to 2.2 rad/s) with smooth accelerations (no jumps); the text's "high speed parabolic motion"
duration: 1.6
start: [0.0, 0.6, 0.6]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  # Sec. 3.3.2: "the end effector is made to track a parabolic trajectory given in Fig. 3.5.a.
  # This 1.2 second motion maps into the joint trajectories shown in Fig. 3.5.b". The figure is
  # not legible in the scan: the end point is the tool position of the earlier joint-space motion's
  # end (joints [1.2, 1.2, 0.9]), the vertex 0.2 m above the chord (docs/decisions.md).
  - {type: cartesian_parabola, duration: 1.2, end_cartesian: [0.16042441, 0.83763027, 0.73812198], height: 0.2}
  - {type: hold, duration: 0.2}
