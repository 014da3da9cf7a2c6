initial:
  q_rad: null
  dq_rad_per_s: [0, 0]
  sigma: 1
