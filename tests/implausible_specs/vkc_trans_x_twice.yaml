# expect: error tasks[0].vkc[1] @16: trans_x y translates o2 along the same axis as trans_x x (no rotation between them)
# trans_x twice: singular for every χ, not at some yaw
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
      - {type: trans_x, coord: y}
      - {type: trans_z, coord: z}
      - {type: rot_z, coord: yaw}
      - {type: rot_y, coord: pitch}
      - {type: rot_x, coord: roll}
    warm_start: {x: -0.55, y: 0, z: 0.45, yaw: 3.1416, pitch: 0, roll: 3.1416}
    outputs:
      - {coord: x, mode: position}
      - {coord: y, mode: position}
      - {coord: z, mode: force}
      - {coord: yaw, mode: position}
      - {coord: pitch, mode: position}
      - {coord: roll, mode: position}
