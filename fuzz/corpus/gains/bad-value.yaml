controller:
  gamma: -1
