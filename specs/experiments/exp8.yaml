# Issue 11, experiment 8 (the joint limits; the scenario format: docs/scenarios.md): the
# two-task spec's joint output lwr_joint_3 sent to 3.3 rad, beyond its position limit
# (2.967 rad), and back to 0. The joint stops at the limit less its margin (0.05 rad), the task
# stops there along its error (TASK_SCALED) without drifting elsewhere, and resumes when the
# set-point comes back. While it is stopped the task is held (docs/math.md, "A blocked task":
# without lwr_joint_6 the task would need 86 times the joint motion of eq. 8, beyond
# solver.motion_ratio's 10): the other joints stand still, none is driven along the null space.
title: lwr_joint_3's set-point beyond its position limit (3.3 rad, the limit 2.967) and back, limits on
spec: ../two_task_lwr.yaml
sensing: estimated
duration: 16.0
setpoints:
  orient.joint:lwr_joint_3:
    - {move: 3.3, start: 1.0, duration: 4.0}
    - {move: 0.0, start: 8.0, duration: 4.0}
windows: {approach: [1.0, 5.0], blocked: [6.0, 8.0], back: [8.0, 12.0], steady: [14.0, 16.0]}
metrics:
  - {kind: joint_margin, bound: {above: 0.049999999, below: 0.050001},
     name: least distance of a joint command to its position limit,
     note: "(the margin 0.05 rad, within 1e-6 rad; never closer)"}
  - {kind: status_steps, bits: [TASK_SCALED], share: true, window: blocked, bound: {above: 99.99},
     name: share of the steps slowed down while the joint is at its bound (TASK_SCALED)}
  - {kind: error_direction, window: blocked, bound: {above: 0.9999},
     name: "direction of the task error kept while stopped: least cos to its first"}
  - {kind: status_steps, bits: [TASK_SCALED], window: steady, bound: {below: 1},
     name: steps slowed down once the set-point has come back (the task resumed)}
  - {kind: error, output: orient.joint:lwr_joint_3, window: steady, bound: {below: 1.0e-3},
     name: lwr_joint_3's error after it came back}
  - {kind: tool_error, window: steady, target: 0, bound: {below: 1},
     name: steady-state tool error}
  - {kind: joint_rate}
  - {kind: joint_rate, window: blocked, bound: {below: 0.1},
     name: peak joint command rate while the task is blocked,
     note: "(held: no joint driven along the null space; without the motion cap 100 %)"}
  - {kind: joint_acceleration, window: blocked, bound: {below: 1},
     name: peak joint command acceleration while the task is blocked,
     note: "(the spec gives no acceleration limits; without the motion cap 6,423 rad/s²)"}
