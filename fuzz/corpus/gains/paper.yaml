controller:
  type: robust_adaptive
  gamma: 10
  epsilon: 0.01
  kd: 30
  eta: 1
  mb: [0.2, 0.2]
source: "paper, section IV"
