# The paper scenario (paper.yaml) with a smoothed reference: on every leg the
# speed ramps up from 0 and back down to 0 at the vertex with |a| <= 2.4 m/s^2
# (trapezoidal profile), so dqd is continuous; each leg takes 0.1 s longer, one
# cycle 4.5667 s, two cycles 9.1333 s. Fields: docs/scenario.md.
name: paper-smoothed
robot:
  link_lengths_m: [1.0, 1.0]
  masses_kg: [1.0, 1.0]
  gravity_m_per_s2: 9.8
  coriolis: christoffel
environment:
  vertices_m: [[0.0, 1.2], [0.5, 1.2], [0.5, 2.0]]
  restitution: 0.0
  baumgarte_rate_per_s: 50
reference:
  kind: smoothed
  max_accel_m_per_s2: 2.4
  waypoints_m: [[0.3, 1.2], [0.5, 1.2], [0.5, 1.5], [0.5, 1.2], [0.3, 1.2]]
  speed_m_per_s: 0.24
  elbow: positive
controller:
  type: robust_adaptive
  gamma: 10
  epsilon: 0.01
  kd: 30
  eta: 1
  mb: [0.2, 0.2]
sensors:
  encoder_bits: 0
  velocity: ideal
simulation:
  integrator: accurate
  control_rate_hz: 1000
  duration_s: 9.1333
