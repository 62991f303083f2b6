# Two tasks on one Panda: the tool's pose over the table and a joint-space posture task on
# panda_joint1 and panda_joint3 (issue 10 §4), in impedance. A 7-joint arm cannot hold a full
# 6-D pose and two joints (m = 8 > n = 7: A and C_y rank-deficient, which `check` refuses), so
# the tool task holds five coordinates, where the tool is (x, y, z), its turn about its own
# axis (yaw) and its tilt in the robot's plane (pitch), and leaves its tilt about the table's x
# (roll) to the posture: the two joint-space directions the five leave are the posture's, so
# nothing drifts (check: A 7×7, rank 7). A push on the tool moves joints 1 and 3 like the
# springs of eq. 27 while the tool holds its place. (Leaving yaw free instead does not work: on
# the Panda only joint 7 turns the tool about its axis, and nothing else would hold it.)
# The URDF is example-robot-data's, named as example-robot-data:PATH (see panda_press.yaml).
name: panda_two_task
description: Panda holding its tool over a table, with a soft posture on joints 1 and 3
robot:
  urdf: example-robot-data:panda_description/urdf/panda.urdf
  tip: panda_link8                  # the flange
  # the pad's centre: the fingertips, 9.5 mm beyond the hand's TCP (see panda_press.yaml)
  tool: {xyz: [0, 0, 0.1129], rpy: [0, 0, -0.7854]}
  # K_q of the FCI joint impedance [N·m/rad] (libfranka's example gains)
  joint_stiffness: [600, 600, 600, 600, 250, 150, 50]
  # the pad 1 cm above the table at (0.5, 0, 0.0905), pointing down
  nominal_q: [0.0, 0.2467, 0.0, -2.4005, 0.0, 2.6472, 0.7854]
objects:
  - name: table
    description: the table's top, 90.5 mm above the robot's base, z up
    pose: {xyz: [0.5, 0, 0.0905], rpy: [0, 0, 0]}
    compliance: [0, 0, 0, 0, 0, 0]  # rigid: the tool does not touch it here
tasks:
  - name: tool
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
      - {coord: z, mode: position}
      - {coord: yaw, mode: position}
      - {coord: pitch, mode: position}
  - name: posture
    outputs:
      - {joint: panda_joint1, mode: impedance, weight: 0.5, kp: 2}
      - {joint: panda_joint3, mode: impedance, weight: 0.5, kp: 2}
solver:
  joint_weights: 1
  damping: 0.01
control:
  period: 0.001                     # the FCI's 1 kHz
  kp: 5.0
