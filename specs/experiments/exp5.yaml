# Table I, experiment 5 (the scenario format: docs/scenarios.md); `reproduce` also runs it with
# the true external torques (variants)
title: h and theta in impedance (w = 0.8), free space, theta from 2 to 1 rad in 5 s
spec: ../cylinder_lwr.yaml
table_i: {experiment: 5, position: r, impedance: "h, θ", situation: Free space}
modes: {cyl.h: "impedance:0.8", cyl.theta: "impedance:0.8"}
sensing: estimated
variants: ["true"]
duration: 16.0
setpoints:
  cyl.theta:
    - {move: 2.0, start: 0.0, duration: 2.0}
    - {move: 1.0, start: 6.0, duration: 5.0}
windows: {move: [6.0, 11.0], steady: [15.0, 16.0]}
metrics:
  - {kind: time_lag, output: cyl.theta, window: move,
     note: eq. 25 with zero force predicts w/((1−w) kp),
     name: "time lag of θ behind θ_d ({sensing} τ_ext)"}
  - {kind: tool_error, window: move, name: max tool tracking error during the move}
  - {kind: force, output: cyl.theta, window: move, stat: rms,
     name: RMS of the sensed τ_θ during the move (inertia leaking into the estimate)}
  - {kind: tool_error, window: steady, target: 0, name: steady-state tool error}
