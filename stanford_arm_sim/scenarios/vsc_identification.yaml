name: vsc_identification
description: The 4 s training reference of Sec. 5.5.1 (Fig. 5.7) - joint 1 follows sin(10t/3), joint 2 sin(20t/3), joint 3 sin(10t), each as A (1 - cos) from rest, the frequencies rounded to 0.5, 1.0 and 1.625 Hz (3.14, 6.28, 10.2 rad/s) so that every joint is at rest again at 4 s.
excites: three frequencies over the working range, for training the networks of Chapter 5
duration: 4.0
start: [0.0, 0.6, 0.6]
segments:
  - {type: cosine, duration: 4.0, amplitude: [0.3, 0.2, 0.1], frequency: [0.5, 1.0, 1.625]}
