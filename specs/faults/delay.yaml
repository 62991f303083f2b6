# Issue 12's late bus (docs/scenarios.md): q and tau_ext arrive 5 periods late from the switch to
# force on (experiment 6); the force loop (K_p T = 0.005 per period) stays stable and follows its
# profile. Against this scenario run without its faults.
title: measurement delay, q and tau_ext 5 steps late in contact (exp. 6)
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
  - {signal: q, kind: delay, steps: 5, start: 3.0, stop: 13.0}
  - {signal: tau_ext, kind: delay, steps: 5, start: 3.0, stop: 13.0}
metrics:
  - {kind: force_deviation, output: cyl.h, source: contact, window: [5.0, 13.0],
     bound: {below: 0.5}}
  - {kind: held_steps, window: [3.0, 13.0], bound: {below: 1}}
