robot: &r
  link_lengths_m: &l [1.0, 1.0]
  masses_kg: *l
controller:
  mb: *l
  bhat0: [0, 0]
