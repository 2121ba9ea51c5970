name: vsc_model_following
description: Model following (5.26) - each joint follows a sinusoidal reference model y_m = y_m0 + A (1 - cos(2 pi f t)) from an initial mismatch, each ending at rest at 3 s (Figs. 5.13-5.14).
excites: a continuously accelerating reference from a mismatched start
duration: 3.0
start: [0.0, 0.6, 0.6]
initial_position: [0.1, 0.5, 0.65]
segments:
  - {type: cosine, duration: 3.0, amplitude: [0.3, 0.2, 0.1], frequency: [0.5, 0.6666666666666666, 1.0]}
