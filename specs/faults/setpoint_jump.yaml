# Issue 12's set-point jump (docs/scenarios.md): y_d of r jumps by 0.2 m at once in free space,
# all outputs in position (experiment 4's moves of theta). r starts where the loop closes at the
# nominal pose, -0.44938 m, and jumps to -0.24938 m. The joint limit handling (issue 11,
# solver.limits: on) keeps every joint within its velocity and position limits, slowing the
# task down along its own direction (TASK_SCALED) instead of commanding what the robot cannot
# do; with solver.limits: off (cli.py simulate --limits off) the same jump runs the joints at
# eight times their velocity limit past a position limit, with warnings only.
title: set-point jump, r by 0.2 m at once in free space (exp. 4)
spec: ../cylinder_lwr.yaml
modes: {cyl.h: position, cyl.theta: position}
duration: 9.0
setpoints:
  cyl.theta:
    - {move: 2.0, start: 0.0, duration: 2.0}
    - {move: 1.0, start: 4.0, duration: 5.0}
  cyl.r:
    - {hold: -0.24938, at: 6.0}
windows: {jump: [6.0, 9.0], settled: [8.5, 9.0]}
metrics:
  - {kind: joint_rate, window: jump}                 # its own bound: within the velocity limits
  - {kind: joint_margin, window: jump}               # and inside the position limits
  - {kind: status_steps, bits: [TASK_SCALED], window: jump, bound: {above: 0},
     note: "(said: the task slowed down)"}
  - {kind: status_steps, bits: [VELOCITY_LIMIT, JOINT_LIMIT], window: jump, bound: {below: 1}}
  - {kind: held_steps, window: jump, bound: {below: 1}, note: "(slowed, not held)"}
  - {kind: error_direction, task: cyl, window: [6.0, 6.5]}
  - {kind: error, output: cyl.r, window: settled, unit: mm}
