# expect: error tasks[0].vkc[4] @19: trans_z pitch translates o2 along the same axis as trans_z z (rot_z yaw between them does not turn it)
# four translations and two rotations
name: world_pose
robot:
  urdf: lwr
  tip: lwr_link_ee
  tool: {xyz: [0, 0, 0.1]}
  joint_stiffness: 1000
  nominal_q: [0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0]
tasks:
  - name: pose
    o1: world
    o2: tool
    vkc:
      - {type: trans_x, coord: x}
      - {type: trans_y, coord: y}
      - {type: trans_z, coord: z}
      - {type: rot_z, coord: yaw}
      - {type: trans_z, coord: pitch}
      - {type: rot_x, coord: roll}
    warm_start: {x: -0.55, y: 0, z: 0.45, yaw: 3.1416, pitch: 0, roll: 3.1416}
    outputs:
      - {coord: x, mode: position}
      - {coord: y, mode: position}
      - {coord: z, mode: force}
      - {coord: yaw, mode: position}
      - {coord: pitch, mode: position}
      - {coord: roll, mode: position}
