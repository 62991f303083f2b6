# Issue 12's sensor dropout as a stale sensor (docs/scenarios.md): tau_ext frozen at its last
# value for 50 ms while the force set-point ramps at 4 N/s (experiment 6): the loop misses 0.2 N
# of the ramp and catches up. Against this scenario run without its faults.
title: sensor dropout, tau_ext frozen for 50 ms during the force ramp (exp. 6)
spec: ../cylinder_lwr.yaml
modes: {cyl.h: position, cyl.theta: position}
duration: 11.0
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
  - {signal: tau_ext, kind: hold, start: 8.0, stop: 8.05}
metrics:
  - {kind: force_deviation, output: cyl.h, source: contact, window: [8.0, 9.0],
     bound: {below: 0.5}}
  - {kind: held_steps, window: [8.0, 8.1], bound: {below: 1}, note: "(finite: taken)"}
