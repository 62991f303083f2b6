# A Franka Emika Panda pressing a flat tool down on a compliant table (issue 10's new-user
# case). The table's frame has z up and the tool points down, so the tool's roll relative to
# the table is π: the start-up closure finds that branch from the warm start (check prints
# "roll = 3.1416"), and the set-points of roll are about π, not 0.
# The URDF is example-robot-data's (a dependency of itasc_spec): robot.urdf names it as
# example-robot-data:PATH, resolved in that package's robots folder.
# Outputs: x, y in position (where to press), z in force (press with tau_y_d < 0: the force the
# robot exerts on the table along the table's +z is negative when it pushes down), yaw, pitch
# and roll in position (the pad flat on the table; a free yaw would drift, `check` says).
name: panda_press
description: Panda pressing a flat pad down on a compliant table
robot:
  urdf: example-robot-data:panda_description/urdf/panda.urdf
  tip: panda_link8                  # the flange
  # the pad's centre: where the fingertips touch, 9.5 mm beyond the hand's TCP (0.1034 m; the
  # URDF's finger collision boxes end there); panda_hand is turned -45° about the flange's z
  tool: {xyz: [0, 0, 0.1129], rpy: [0, 0, -0.7854]}
  # K_q of the FCI joint impedance [N·m/rad] (libfranka's example gains)
  joint_stiffness: [600, 600, 600, 600, 250, 150, 50]
  # the pad 1 cm above the table at (0.5, 0, 0.0905), pointing down
  nominal_q: [0.0, 0.2467, 0.0, -2.4005, 0.0, 2.6472, 0.7854]
objects:
  - name: table
    description: the table's top, 90.5 mm above the robot's base, z up; a rubber mat on it
    pose: {xyz: [0.5, 0, 0.0905], rpy: [0, 0, 0]}
    compliance: [6.0e-4, 6.0e-4, 2.0e-4, 0, 0, 0]   # [m/N] x3 (5 kN/m normal, 1.7 kN/m in shear), [rad/(N·m)] x3
tasks:
  - name: press
    o1: table
    o2: tool
    vkc:
      - {type: trans_x, coord: x}
      - {type: trans_y, coord: y}
      - {type: trans_z, coord: z}
      - {type: rot_z, coord: yaw}
      - {type: rot_y, coord: pitch}
      - {type: rot_x, coord: roll}
    warm_start: {x: 0, y: 0, z: 0.01, yaw: 0, pitch: 0, roll: 0}   # roll: π is found
    outputs:
      - {coord: x, mode: position}
      - {coord: y, mode: position}
      - {coord: z, mode: force, kp: 4}
      - {coord: yaw, mode: position}
      - {coord: pitch, mode: position}
      - {coord: roll, mode: position}
solver:
  joint_weights: 1
  damping: 0.01
control:
  period: 0.001                     # the FCI's 1 kHz
  kp: 5.0
