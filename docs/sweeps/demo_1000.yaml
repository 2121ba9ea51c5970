# The 1,000-run sweep of the benchmark (`make sweep-demo`): 10 payload masses x
# 10 sensor-noise seeds x 10 RLS forgetting factors, control 2 on unknown_load
# (the grasp of Fig. 3.9, its cube's mass varied), sensor noise 0.1 mrad / 0.1 mm.
#   arm_sweep docs/sweeps/demo_1000.yaml --out out/sweep-demo
sweep: 1
name: demo_1000
description: payload mass x noise seed x forgetting factor on unknown_load under control 2
base:
  scenario: unknown_load
  controller: mrac2
  plant: {sensor_noise: 1.0e-4}
axes:
  plant.payload_mass: {grid: {start: 1.0, stop: 10.0, num: 10}}
  plant.noise_seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  mrac.forgetting: {grid: {start: 0.9, stop: 0.999, num: 10}}
