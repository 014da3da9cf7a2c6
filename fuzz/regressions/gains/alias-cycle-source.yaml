source: &s [*s]
controller:
  kd: 1
