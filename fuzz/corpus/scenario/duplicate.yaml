controller:
  kd: 30
controller:
  gamma: 10
  gamma: 20
