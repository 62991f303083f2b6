# Issue 12's burst of bad packets (docs/scenarios.md): q and tau_ext NaN for 100 periods in
# contact (experiment 6): each of those steps is held (q_cmd kept, the robot's joint impedance
# holds the pose), and the loop resumes without a jump in the command. Against this scenario run
# without its faults.
title: NaN burst, q and tau_ext NaN for 100 steps in contact (exp. 6)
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
  - {signal: q, kind: nan, start: 11.2, stop: 11.2995}
  - {signal: tau_ext, kind: nan, start: 11.2, stop: 11.2995}
metrics:
  - {kind: held_steps, window: [11.2, 11.4], bound: {above: 99, below: 101}, note: "(exactly 100)"}
  - {kind: force_deviation, output: cyl.h, source: contact, window: [11.2, 13.0],
     bound: {below: 1.0}}
  - {kind: joint_rate, window: [11.3, 11.5], bound: {below: 5.0}, note: "(no jump on resuming)"}
