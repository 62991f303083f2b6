# Table I, experiment 1 (the scenario format: docs/scenarios.md)
title: all outputs in position, pushed by a person
spec: ../cylinder_lwr.yaml
table_i: {experiment: 1, position: "h, θ, r", situation: HRI}
modes: {cyl.h: position, cyl.theta: position}
sensing: estimated
duration: 6.0
pushes:
  - {start: 0.5, ramp: 0.3, hold: 2.0, release: 0.3, force: [0, 10, -10]}
windows: {push: [0.5, 3.1], steady: [5.0, 6.0]}
metrics:
  - {kind: tool_error, window: push, name: max tool deviation during the push}
  - kind: tool_error
    window: steady
    name: steady-state tool error after release
    target: 0
    bound: {below: 1}
