# Table I, experiment 4 (the scenario format: docs/scenarios.md)
title: all outputs in position, free space, theta from 2 to 1 rad in 5 s
spec: ../cylinder_lwr.yaml
table_i: {experiment: 4, position: "h, θ, r", situation: Free space}
modes: {cyl.h: position, cyl.theta: position}
sensing: estimated
duration: 12.0
setpoints:
  cyl.theta:
    - {move: 2.0, start: 0.0, duration: 2.0}
    - {move: 1.0, start: 4.0, duration: 5.0}
windows: {move: [4.0, 9.0], steady: [11.0, 12.0]}
metrics:
  - {kind: tool_error, window: move, name: max tool tracking error during the move}
  - {kind: error, output: cyl.theta, window: move, name: max θ tracking error during the move}
  - {kind: tool_error, window: steady, target: 0, bound: {below: 1},
     name: steady-state tool error}
