# Table I, experiment 6 (the scenario format: docs/scenarios.md)
title: theta and r in position, h in force, in contact with the table
spec: ../cylinder_lwr.yaml
table_i: {experiment: 6, position: "θ, r", force: h, situation: Contact}
modes: {cyl.h: position, cyl.theta: position}
sensing: estimated
duration: 18.0
setpoints:
  # approach: the stylus tip 2 mm above the table top (z = 0.3, o1 at z = 0.5: h = -0.198)
  cyl.h:
    - {move: -0.198, start: 0.0, duration: 2.5}
forces:
  cyl.h:
    - {hold: -1.0}
    - {move: -21.0, start: 6.0, duration: 5.0}
    - {move: -1.0, start: 12.0, duration: 5.0}
switches:
  - {at: 3.0, output: cyl.h, mode: force}
windows: {contact: [5.0, 6.0], profile: [6.0, 18.0]}
metrics:
  - {kind: force_error, output: cyl.h, window: profile, stat: rms, target: 0,
     bound: {below: 0.5}, name: RMS force-tracking error along h (controller's τ_h)}
  - {kind: force_error, output: cyl.h, source: contact, window: profile, stat: rms, target: 0,
     name: RMS error of the true contact force}
  - {kind: tool_motion, window: profile, name: max tool motion during the force profile}
