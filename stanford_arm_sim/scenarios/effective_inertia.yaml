name: effective_inertia
description: The boom tilts from near-vertical towards horizontal and extends while joint 1 swings, 1.2 s with the learning signal, one acceleration discontinuity at 0.85 s (Sec. 3.3.3, Fig. 3.7; OCR lines 3141-3161).
excites: variation of the diagonal (effective) inertia H11 (the boom's 2.51 kg m^2 transverse inertia times sin^2 q2, plus m3 times the COM radius squared) while joint 1 accelerates, and one jump of every joint's acceleration at 0.85 s
duration: 1.2
start: [0.0, 0.3, 0.45]
preamble: {duration: 0.2, amplitude: [0.01, 0.01, 0.005]}
segments:
  # Sec. 3.3.3: "this 1.2 second motion causes a significant change in h11 ... a learning signal is
  # applied during the first 0.2 sec. ... before the trajectory of interest starts at t = 0.2 sec."
  # (OCR lines 3141-3146) and "the marked deviation at t = 0.85 sec. which is caused by a
  # discontinuity in acceleration at that instant" (lines 3159-3161). Fig. 3.7.a is not legible:
  # a minimum-jerk move (smooth, from rest at 0.2 s to rest at 0.85 s), then a move whose
  # acceleration jumps at its start and is back to zero at 1.2 s (docs/decisions.md).
  - {type: quintic, duration: 0.65, to: [0.6, 1.2, 0.65]}
  - {type: quartic, duration: 0.35, to: [0.75, 1.4, 0.75]}
