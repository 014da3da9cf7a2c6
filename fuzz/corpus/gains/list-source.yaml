controller:
  kd: 30
source: [a, b]
extra: 1
