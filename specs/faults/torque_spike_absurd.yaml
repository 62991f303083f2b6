# A torque sample no sensor can give (docs/scenarios.md): 1e6 N.m on joint 2 for one period (issue
# 12's 1e300 corrupted the state for good). Beyond 10 x the joint's effort limit, that step is
# held (IMPLAUSIBLE_MEASUREMENT) and the run goes on as if the sample had not come: against this
# scenario run without its faults, nothing changes.
title: absurd torque sample, 1e6 N.m on joint 2 for 1 ms in contact (exp. 6)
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
  - {signal: tau_ext, kind: offset, joints: [lwr_joint_2], value: 1.0e6, start: 11.2,
     stop: 11.2005}
metrics:
  - {kind: held_steps, window: [11.2, 11.3], bound: {above: 0, below: 2}, note: "(exactly 1)"}
  - {kind: status_steps, bits: [IMPLAUSIBLE_MEASUREMENT], window: [11.2, 11.3],
     bound: {above: 0, below: 2}, note: "(exactly 1)"}
  - {kind: force_deviation, output: cyl.h, source: contact, window: [11.2, 13.0],
     bound: {below: 0.01}}
  - {kind: tool_deviation, window: [11.2, 13.0], bound: {below: 0.001}}
