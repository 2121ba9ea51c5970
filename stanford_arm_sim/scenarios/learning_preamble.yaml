name: learning_preamble
description: Only the 0.2 s learning signal that precedes the Chapter 3 motions, then rest.
excites: small, rich motion of every joint for on-line estimators to converge on
duration: 0.4
start: [0.0, 0.6, 0.6]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  - {type: hold, duration: 0.2}
