# The cylinder task of cylinder_lwr.yaml (read that file first) for a force-controlled approach
# that may find nothing: h carries a travel bound, the search distance of the approach. In force
# (or impedance) mode the force branch of eq. 25 moves h at most 50 mm from its set-point y_d;
# beyond, h holds its position and the status has CONTACT_LOST (docs/spec.md). The runtime's
# loss-of-contact case (specs/faults/contact_lost.yaml) removes the table under the tool.
# Everything else is cylinder_lwr.yaml's (tests/spec/test_search_spec.py keeps them in step).
name: cylinder_lwr_search
description: Hybrid position-impedance-force task in cylindrical coordinates (paper, Fig. 3)
robot:
  urdf: lwr
  tip: lwr_link_ee
  tool: {xyz: [0, 0, 0.1], rpy: [0, 0, 0]}   # a 10 cm stylus along the flange z axis
  base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
  joint_stiffness: 1000          # K_q [N·m/rad], the LWR's joint impedance mode (eq. 12)
  nominal_q: [0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0]   # tool at about (-0.55, 0, 0.45), pointing down
  position_margins: 0.05         # [rad] kept from the URDF's position limits (solver.limits)
objects:
  - name: cylinder
    description: the virtual cylinder's frame, above the table (eq. 29)
    pose: {xyz: [-1, 0, 0.5], rpy: [0, 0, 0]}
    compliance: [0, 0, 0, 0, 0, 0]   # rigid; [m/N]x3, [rad/(N·m)]x3 in the object frame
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
    # the branch with r < 0, tool between the robot and the axis (the paper's Fig. 4 branch)
    warm_start: {h: -0.05, theta: 1.5708, r: -0.45, alpha: 3.1416, beta: 0, gamma: -1.5708}
    outputs:
      - {coord: h, mode: impedance, weight: 0.8, travel: 0.05}   # [m] search distance
      - {coord: theta, mode: impedance, weight: 0.8}
      - {coord: r, mode: position}
      - {coord: alpha, mode: position}
      - {coord: beta, mode: position}
      - {coord: gamma, mode: position}
solver:
  joint_weights: 1
  damping: 0.01                  # λ of the damped least-squares solver
  closure_iterations: 3          # as cylinder_lwr.yaml (docs/math.md)
control:
  period: 0.001                  # [s], the LWR's 1 kHz FRI
  kp: 5.0                        # K_p [1/s] of every output that does not set its own
