# Issue 12's sensor dropout (the scenario format: docs/scenarios.md): tau_ext reads 0 for 50 ms
# while the tool presses 20 N on the table (experiment 6's approach, switch and force ramp). The
# force loop then sees no force at all and moves h at K_p C_hh |F| against the robot's own
# stiffness: the contact force rises by K_p T |F| = 5/s x 0.05 s x 20 N = 5.3 N with a tip that
# slides freely on the table, up to C_hh (C_y^-1)_hh = 3.1 times that with a tip stuck by
# friction; it returns once the sensor is back (the tip's slow stick-slip tail included). The
# deviations are against this scenario run without its faults.
title: sensor dropout, tau_ext zero for 50 ms in contact (exp. 6)
spec: ../cylinder_lwr.yaml
modes: {cyl.h: position, cyl.theta: position}
duration: 13.0
setpoints:
  cyl.h:
    - {move: -0.198, start: 0.0, duration: 2.5}   # the stylus tip 2 mm above the table
forces:
  cyl.h:
    - {hold: -1.0}
    - {move: -21.0, start: 6.0, duration: 5.0}
switches:
  - {at: 3.0, output: cyl.h, mode: force}
faults:
  - {signal: tau_ext, kind: zero, start: 11.2, stop: 11.25}
metrics:
  - {kind: force_deviation, output: cyl.h, source: contact, window: [11.2, 11.5],
     bound: {ratio: [1.0, 3.2]}, note: "(free to stuck tip)"}
  - {kind: force_deviation, output: cyl.h, source: contact, window: [12.2, 13.0],
     bound: {below: 1.0}, note: "(1 s later)"}
  - {kind: held_steps, window: [11.2, 11.3], bound: {below: 1}, note: "(finite: taken)"}
