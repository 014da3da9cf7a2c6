# The paper's task in 3-D on a Franka Emika Panda (data/robots/panda.urdf,
# Franka's published kinematics and the identified inertial parameters of
# Gaz et al. 2019): a redundant arm (7 joints for a 6-D task). The tool
# point (0.1 m beyond the flange, pointing down) slides along a table
# (z = 0.2 in the base frame) to a wall (x = 0.6), up the wall to z = 0.45,
# back down and back along the table; the path repeats, 4.17 s per cycle.
# Redundancy: joint 3 (index 2, the upper-arm rotation) is held at its seed
# value 0 (reference.posture_joints), which keeps the joint path unique and
# periodic (docs/robots.md).
name: panda-table-wall
robot:
  urdf: ../robots/panda.urdf
  base_link: panda_link0
  tip_link: flange
  tool_offset_m: [0.0, 0.0, 0.1]
  gravity_vector_m_per_s2: [0.0, 0.0, -9.81]
environment:
  faces:
    - {normal: [0, 0, 1], offset_m: 0.2}    # the table, z = 0.2
    - {normal: [-1, 0, 0], offset_m: -0.6}  # the wall, x = 0.6
  restitution: 0.0
  baumgarte_rate_per_s: 50
reference:
  kind: paper
  waypoints_m: [[0.35, 0.0, 0.2], [0.6, 0.0, 0.2], [0.6, 0.0, 0.45], [0.6, 0.0, 0.2], [0.35, 0.0, 0.2]]
  speed_m_per_s: 0.24
  # Franka's "ready" posture: picks the IK branch
  q_seed_rad: [0.0, -0.7854, 0.0, -2.3562, 0.0, 1.5708, 0.7854]
  posture_joints: [2]
# Gains: the paper's gamma, epsilon, eta and MB, with kd = 2 instead of 30
# (lambda_min(M) = 3.6e-3 kg m^2: kd T_s / lambda_min must stay below 2, and
# kd = 30 makes it 8). The tracking is poor for the reason given in
# ur5e-table-wall.yaml (docs/robots.md, "Findings").
controller:
  type: robust_adaptive
  gamma: 10
  epsilon: 0.01
  kd: 2
  eta: 1
  mb: 0.2
sensors:
  encoder_bits: 0
  velocity: ideal
simulation:
  integrator: accurate
  control_rate_hz: 1000
  duration_s: 8.3333
