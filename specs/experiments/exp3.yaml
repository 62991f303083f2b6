# Table I, experiment 3 (the scenario format: docs/scenarios.md)
title: h and theta in force (null reference), pushed by a person
spec: ../cylinder_lwr.yaml
table_i: {experiment: 3, position: r, force: "h, θ", situation: HRI}
modes: {cyl.h: force, cyl.theta: force}
sensing: estimated
duration: 8.0
pushes:
  - {start: 0.5, ramp: 0.3, hold: 3.0, release: 0.3, force: [0, 10, -10]}
hands:
  - {start: 5.0, stop: 8.0, velocity: [0.0, -0.05, 0.02], stiffness: 300, damping: 20}
windows: {damper: [1.8, 3.8]}
metrics:
  - {kind: damper_velocity, output: cyl.h, window: damper, bound: {relative: 0.10},
     name: velocity of h under the push (eq. 28 damper)}
  - {kind: damper_velocity, output: cyl.theta, window: damper, bound: {relative: 0.10},
     name: velocity of theta under the push (eq. 28 damper)}
  - {kind: error, output: cyl.r, window: damper, unit: mm, target: 0, bound: {below: 1},
     name: max deviation of r from the cylinder under the push}
  - {kind: error, output: cyl.r, unit: mm,
     name: "max deviation of r over the whole run (release, hand)"}
