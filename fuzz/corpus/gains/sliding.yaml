controller:
  type: sliding_mode
  mb: [20, 20]
  kd: -30
