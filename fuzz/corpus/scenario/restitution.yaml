environment:
  restitution: 0.5
  baumgarte_rate_per_s: .inf
