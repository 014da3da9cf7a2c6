simulation:
  duration_s: 1e6
