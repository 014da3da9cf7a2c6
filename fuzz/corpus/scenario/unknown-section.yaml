controler:
  kd: 30
