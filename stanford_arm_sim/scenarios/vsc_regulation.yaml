name: vsc_regulation
description: Regulation of Sec. 5.5 - the reference stands at the Cartesian goal (0.3, 0.5, 0.5) m, the arm starts at rest at the reachable (0.5, 0.2, 0.9) m of cartesian_goal (Figs. 5.10-5.11).
excites: a large initial error removed by the reaching and sliding phases, with no motion of the reference
duration: 4.0
start_cartesian: [0.3, 0.5, 0.5]
initial_cartesian: [0.5, 0.2, 0.9]
segments:
  - {type: hold, duration: 4.0}
