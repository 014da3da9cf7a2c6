controller:
  type: pid
