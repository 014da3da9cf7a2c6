controller:
  type: none
  mb: [0, 0]
