# Two tasks on one Panda: the press of panda_press.yaml (the pad on the table, z in force)
# and an elbow task on panda_link4, a link in the middle of the arm (issue 10 §4): its y in the
# world in impedance, keeping the elbow in the robot's x-z plane (away from whatever stands
# beside the robot) without fighting a push on it. The elbow task's J_r is panda_link4's, moved
# by the first four joints only; its other five coordinates are left free. m = 7 outputs for
# n = 7 joints: the elbow takes the Panda's redundancy (the press leaves one joint-space
# direction, the elbow's swivel, which moves the elbow sideways).
# The URDF is example-robot-data's, named as example-robot-data:PATH (see panda_press.yaml).
name: panda_two_task
description: Panda pressing a pad on a table while keeping its elbow in its plane
robot:
  urdf: example-robot-data:panda_description/urdf/panda.urdf
  tip: panda_link8                  # the flange
  # the pad's centre: the hand's TCP (panda_hand is turned -45° about the flange's z)
  tool: {xyz: [0, 0, 0.1034], rpy: [0, 0, -0.7854]}
  # K_q of the FCI joint impedance [N·m/rad] (libfranka's example gains)
  joint_stiffness: [600, 600, 600, 600, 250, 150, 50]
  # the pad 1 cm above the table at (0.5, 0, 0.1), pointing down
  nominal_q: [0.0, 0.2467, 0.0, -2.4005, 0.0, 2.6472, 0.7854]
objects:
  - name: table
    description: the table's top, 0.1 m above the robot's base, z up; a rubber mat on it
    pose: {xyz: [0.5, 0, 0.1], rpy: [0, 0, 0]}
    compliance: [1.0e-5, 1.0e-5, 2.0e-4, 0, 0, 0]   # [m/N] x3 (5 kN/m normal), [rad/(N·m)] x3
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
  - name: elbow
    o1: world
    o2: panda_link4                 # the elbow, moved by panda_joint1 to panda_joint4
    vkc:
      - {type: trans_x, coord: ex}
      - {type: trans_y, coord: ey}
      - {type: trans_z, coord: ez}
      - {type: rot_z, coord: eyaw}
      - {type: rot_y, coord: epitch}
      - {type: rot_x, coord: eroll}
    warm_start: {ex: 0.157, ey: 0, ez: 0.619, eyaw: 3.1416, epitch: 0.494, eroll: -1.5708}
    outputs:
      - {coord: ey, mode: impedance, weight: 0.9, kp: 2}   # about 2 kN/m (eq. 27)
solver:
  joint_weights: 1
  damping: 0.01
control:
  period: 0.001                     # the FCI's 1 kHz
  kp: 5.0
