# The set-up of Borghesan & De Schutter, section VI: a KUKA LWR 4+ whose tool is constrained in
# cylindrical coordinates around a vertical axis through o1 (eq. 29: o1 at (-1, 0, 0.5) in the
# world, axes aligned). VKC: TransZ h, RotZ theta, TransY r, RotX alpha, RotY beta, RotZ gamma.
# Outputs h and theta in impedance (w = 0.8), the rest in position: the paper's experiment 2.
# Table I's other mode combinations: `--mode h=position --mode theta=position` (exp. 1, 4),
# `--mode h=force --mode theta=force` (exp. 3), `--mode h=force --mode theta=position` (exp. 6).
name: cylinder_lwr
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
      - {coord: h, mode: impedance, weight: 0.8}
      - {coord: theta, mode: impedance, weight: 0.8}
      - {coord: r, mode: position}
      - {coord: alpha, mode: position}
      - {coord: beta, mode: position}
      - {coord: gamma, mode: position}
solver:
  joint_weights: 1
  damping: 0.01                  # λ of the damped least-squares solver
  # Newton steps of the loop closure per control step, from the last step's χ_f: at 1 kHz,
  # 3 reach rounding (4e-16) with joints at their velocity limits, 6e-10 at ten times them
  # (docs/math.md); the residual is checked every step (CLOSURE_NOT_CONVERGED holds it)
  closure_iterations: 3
control:
  period: 0.001                  # [s], the LWR's 1 kHz FRI
  kp: 5.0                        # K_p [1/s] of every output that does not set its own
