# The paper's simulation (Jasim & Plapper, section IV) as specified in SPEC.md:
# 2-link arm, L-shaped guide with the corner at (0.5, 1.2), constant-speed
# reference with hard edges, controller of Theorem 3 with the paper's gains,
# ideal sensors, two full cycles. Every field is documented in docs/scenario.md.
name: paper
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
  encoder_bits: 0
  velocity: ideal
simulation:
  integrator: accurate
  control_rate_hz: 1000
  duration_s: 8.3333
----
controller.gamma=20
initial.q_rad=[0.1, 0.2]
initial.sigma=2
