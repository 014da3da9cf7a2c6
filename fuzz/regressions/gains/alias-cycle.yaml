controller:
  mb: &m [*m]
