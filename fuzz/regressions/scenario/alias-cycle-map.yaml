controller: &c
  kd: *c
