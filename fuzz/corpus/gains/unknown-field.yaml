controller:
  gama: 3
