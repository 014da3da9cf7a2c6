controller:
  eta: 1: 2
