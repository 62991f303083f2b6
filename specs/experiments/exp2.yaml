# Table I, experiment 2 (the scenario format: docs/scenarios.md)
title: h and theta in impedance (w = 0.8), pushed by a person
spec: ../cylinder_lwr.yaml
table_i: {experiment: 2, position: r, impedance: "h, θ", situation: HRI}
modes: {cyl.h: "impedance:0.8", cyl.theta: "impedance:0.8"}
sensing: estimated
duration: 14.0
pushes:
  - {start: 0.5, ramp: 0.3, hold: 6.0, release: 0.3, force: [0, 10, -10]}
windows: {static: [5.8, 6.8], release: [7.1, 14.0]}
metrics:
  - {kind: static_displacement, output: cyl.h, window: static, bound: {relative: 0.10},
     name: static displacement of h (eq. 26)}
  - {kind: stiffness, output: cyl.h, window: static, note: (diagonal form),
     name: stiffness along h (eq. 27)}
  - {kind: static_displacement, output: cyl.theta, window: static, bound: {relative: 0.10},
     name: static displacement of theta (eq. 26)}
  - {kind: stiffness, output: cyl.theta, window: static, note: (diagonal form),
     name: stiffness along theta (eq. 27)}
  - {kind: time_constant, output: cyl.h, window: release, bound: {relative: 0.25},
     name: return time constant of h after release}
