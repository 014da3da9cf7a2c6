# The paper's simulation (data/scenarios/paper.yaml) on the paper's arm loaded
# from a URDF (data/robots/paper_2link.urdf) and evaluated with KDL instead of
# the closed forms: point masses of 1 kg at the tips of 1 m links, in the x-y
# plane. The controller runs on absolute joint angles (robot.coordinates), as
# in the paper, so trace.csv's q1, q2 are the paper's angles; the reference's
# joint path comes from the numerical IK (started at q_seed_rad, on the
# elbow-positive branch of paper.yaml). Its trace agrees with paper.yaml's to
# 1e-9 rad (tests/test_cli_simulate.cpp). Every field: docs/scenario.md.
name: paper-urdf
robot:
  urdf: ../robots/paper_2link.urdf
  base_link: base
  tip_link: link2
  tool_offset_m: [0.0, 1.0, 0.0]
  coordinates: absolute
  gravity_vector_m_per_s2: [0.0, -9.8, 0.0]
environment:
  vertices_m: [[0.0, 1.2], [0.5, 1.2], [0.5, 2.0]]
  restitution: 0.0
  baumgarte_rate_per_s: 50
reference:
  kind: paper
  waypoints_m: [[0.3, 1.2], [0.5, 1.2], [0.5, 1.5], [0.5, 1.2], [0.3, 1.2]]
  speed_m_per_s: 0.24
  q_seed_rad: [-0.66, 1.15]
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
