# expect: solver.motion_ratio: 0.5 is outside 1 .. 1e6
# expect-line: 34
# a cap below eq. 8's own joint motion (κ < 1: no step could meet it)
name: cylinder_lwr
robot:
  urdf: lwr
  tip: lwr_link_ee
  tool: {xyz: [0, 0, 0.1], rpy: [0, 0, 0]}
  joint_stiffness: 1000
  nominal_q: [0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0]
objects:
  - name: cylinder
    pose: {xyz: [-1, 0, 0.5], rpy: [0, 0, 0]}
    compliance: [0, 0, 0, 0, 0, 0]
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
      - {coord: h, mode: impedance, weight: 0.8}
      - {coord: theta, mode: impedance, weight: 0.8}
      - {coord: r, mode: position}
      - {coord: alpha, mode: position}
      - {coord: beta, mode: position}
      - {coord: gamma, mode: position}
solver: {joint_weights: 1, damping: 0.01, motion_ratio: 0.5}
control: {period: 0.001, kp: 5.0}
