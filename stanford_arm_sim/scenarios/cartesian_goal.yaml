name: cartesian_goal
description: Regulation of the tool to the Cartesian goal (0.3, 0.5, 0.5) m, converted to joints by closed-form inverse kinematics (Ch. 5 goal).
excites: a large rest-to-rest move defined in the base frame
duration: 2.5
start_cartesian: [0.5, 0.2, 0.9]
segments:
  - {type: quintic, duration: 2.0, to_cartesian: [0.3, 0.5, 0.5]}
  - {type: hold, duration: 0.5}
