controller:
  type: robust_adaptive
  gamma: 12.5
  epsilon: 0.005
  kd: 41.25
  eta: 2.5
  mb: [0.35, 0.3]
  bhat0: [0, 0.1]
  torque_limit_nm: 100
source: "tuner: objective rms, seed 1"
