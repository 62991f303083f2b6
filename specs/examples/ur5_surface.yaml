# A UR5 following the surface of a pipe with a roller: cylindrical coordinates about the pipe's
# axis (issue 10's second new-user case). The pipe lies along the world's x axis; the VKC from
# the pipe's frame goes along its axis (s), turns about it (phi) and out along the radius (r)
# to the tool, then turns the tool (a, b, c). Outputs: s and phi in position (where on the
# pipe), r in force (press on the surface: tau_y_d < 0, the force the robot exerts along +r,
# away from the axis, is negative when it pushes in), a and b in position (the roller normal
# to the surface). c, the turn about the tool's axis, is left to a joint-space posture task on
# wrist_3_joint (issue 10 §4), which keeps that joint near its middle (cable wind-up).
# The surface-following stiffness changes along the pipe: `check --q-csv
# specs/examples/ur5_surface_path.csv` reports eqs. 27/28 along a pass over it.
# The URDF is example-robot-data's (a dependency of itasc_spec), named as example-robot-data:PATH.
name: ur5_surface
description: UR5 rolling along the top of a pipe, pressing on its surface
robot:
  urdf: example-robot-data:ur_description/urdf/ur5_robot.urdf
  tip: tool0                        # the flange
  tool: {xyz: [0, 0, 0.1]}          # the roller's contact point, 10 cm out
  # the stiffness of the UR's joint position control [N·m/rad], shoulder to wrist
  joint_stiffness: [3000, 3000, 3000, 1000, 1000, 1000]
  # the roller 5 mm above the top of the pipe at s = 0.45, pointing down
  nominal_q: [0.0019, -1.6535, 1.7439, -1.6612, -1.5708, 0.0019]
objects:
  - name: pipe
    description: the pipe's axis (x) 0.2 m up, 0.11 m to the side; radius 0.09 m
    pose: {xyz: [0, 0.11, 0.2], rpy: [0, 0, 0]}
    compliance: [1.0e-6, 1.0e-6, 1.0e-5, 0, 0, 0]   # [m/N] x3, [rad/(N·m)] x3: a steel pipe on soft mounts
tasks:
  - name: pipe
    o1: pipe
    o2: tool
    vkc:
      - {type: trans_x, coord: s}
      - {type: rot_x, coord: phi}
      - {type: trans_z, coord: r}
      - {type: rot_x, coord: a}
      - {type: rot_y, coord: b}
      - {type: rot_z, coord: c}
    warm_start: {s: 0.45, phi: 0, r: 0.095, a: 3.1416, b: 0, c: 1.5708}
    outputs:
      - {coord: s, mode: position}
      - {coord: phi, mode: position}
      - {coord: r, mode: force, kp: 4}
      - {coord: a, mode: position}
      - {coord: b, mode: position}
  - name: posture
    outputs:
      - {joint: wrist_3_joint, mode: impedance, weight: 0.5, kp: 1}
solver:
  joint_weights: 1
  damping: 0.01
control:
  period: 0.002                     # RTDE at 500 Hz
  kp: 5.0
