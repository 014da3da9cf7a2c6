# The paper scenario (paper.yaml) with the sensors of a real arm: 20-bit
# encoders (2*pi/2^20 = 6.0e-6 rad) and joint velocity by backward difference of
# the measured positions, no filter. This is where chattering against epsilon
# becomes visible (SPEC section 4). Fields: docs/scenario.md.
name: paper-encoder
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
  kind: paper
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
  encoder_bits: 20
  velocity: difference
simulation:
  integrator: accurate
  control_rate_hz: 1000
  duration_s: 8.3333
