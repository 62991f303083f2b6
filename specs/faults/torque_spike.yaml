# Issue 12's torque spike (docs/scenarios.md): 50 N.m on joint 2 for one period while the tool
# presses 20 N (experiment 6), within 10 x the joint's effort (1760 N.m): taken. The force loop
# reacts for one period: h moves by K_p T (C_y dtau_y)_h, dtau_y the jump it sees in tau_y, and
# the force by that over C_hh with a freely sliding tip, up to C_hh (C_y^-1)_hh = 3.1 times that
# with a tip stuck by friction (in 1 ms it cannot slide). Against this scenario without faults.
title: torque spike, 50 N.m on joint 2 for 1 ms in contact (exp. 6)
spec: ../cylinder_lwr.yaml
modes: {cyl.h: position, cyl.theta: position}
duration: 13.0
setpoints:
  cyl.h:
    - {move: -0.198, start: 0.0, duration: 2.5}
forces:
  cyl.h:
    - {hold: -1.0}
    - {move: -21.0, start: 6.0, duration: 5.0}
switches:
  - {at: 3.0, output: cyl.h, mode: force}
faults:
  - {signal: tau_ext, kind: offset, joints: [lwr_joint_2], value: 50.0, start: 11.2,
     stop: 11.2005}
metrics:
  - {kind: force_deviation, output: cyl.h, source: contact, window: [11.2, 12.2],
     bound: {ratio: [1.0, 3.2]}, note: "(free to stuck tip)"}
  - {kind: tool_deviation, window: [11.2, 12.2], bound: {below: 0.1}}
  - {kind: held_steps, window: [11.2, 11.3], bound: {below: 1}, note: "(plausible: taken)"}
