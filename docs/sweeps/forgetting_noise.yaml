# Example sweep: how the MRAC's RLS forgetting factor and sensor noise shape
# tracking on the unknown-load motion (Sec. 3.3, Fig. 3.9).
#   arm_sweep docs/sweeps/forgetting_noise.yaml --out out/sweeps/forgetting_noise
# 4 forgetting factors x 3 noise levels x 3 repeats (each its own noise seed) = 36 runs.
sweep: 1
name: forgetting_noise
description: forgetting factor x sensor noise on unknown_load under control 2
base:
  scenario: unknown_load
  controller: mrac2
  band: 0.005
axes:
  mrac.forgetting: [0.9, 0.95, 0.98, 0.995]
  plant.sensor_noise: [0.0, 1.0e-4, 1.0e-3]   # sigma (rad, m); velocity std sqrt(2) sigma / T
repeats: 3
