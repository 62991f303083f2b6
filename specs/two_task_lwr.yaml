# Two tasks on one LWR: the cylinder task (h in impedance, theta and r in position) and a world
# task that keeps the tool pointing down (pitch, roll in position), plus the elbow joint
# lwr_joint_3 in position (a joint output, C_q). m = 6 outputs for n = 7 joints.
name: two_task_lwr
robot:
  urdf: lwr
  tip: lwr_link_ee
  tool: {xyz: [0, 0, 0.1], rpy: [0, 0, 0]}
  joint_stiffness: [1500, 1500, 1000, 1000, 800, 500, 500]
  nominal_q: [0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0]
  position_margins: 0.05  # [rad] kept from the URDF's position limits (solver.limits)
objects:
  - name: cylinder
    pose: {xyz: [-1, 0, 0.5], rpy: [0, 0, 0]}
    compliance: [2.0e-4, 2.0e-4, 1.0e-4, 0, 0, 0]
tasks:
  - name: cyl
    o1: cylinder
    o2: tool
    vkc:
      - {type: trans_z, coord: h}
      - {type: rot_z, coord: theta}
      - {type: trans_y, coord: r}
      - {type: rot_x, coord: alpha}
      - {type: rot_y, coord: beta}
      - {type: rot_z, coord: gamma}
    warm_start: {h: -0.05, theta: 1.5708, r: -0.45, alpha: 3.1416, beta: 0, gamma: -1.5708}
    outputs:
      - {coord: h, mode: impedance, weight: 0.5, kp: 4}
      - {coord: theta, mode: position}
      - {coord: r, mode: position, conflict_weight: 2}
  - name: orient
    o1: world
    o2: tool
    vkc:
      - {type: trans_x, coord: x}
      - {type: trans_y, coord: y}
      - {type: trans_z, coord: z}
      - {type: rot_z, coord: yaw}
      - {type: rot_y, coord: pitch}
      - {type: rot_x, coord: roll}
    warm_start: {x: -0.55, y: 0, z: 0.45, yaw: 3.1416, pitch: 0, roll: 3.1416}
    outputs:
      - {coord: pitch, mode: position}
      - {coord: roll, mode: force, kp: 3}
      - {joint: lwr_joint_3, mode: position, kp: 2}
solver:
  joint_weights: [1, 1, 1, 1, 2, 2, 2]
  damping: 0.02
control:
  period: 0.001
  kp: 5.0
