# Issue 12's set-point jump (docs/scenarios.md): y_d of r jumps by 0.2 m at once in free space,
# all outputs in position (experiment 4's moves of theta). r starts where the loop closes at the
# nominal pose, -0.44938 m, and jumps to -0.24938 m. Until the hard joint limits (issue 11) are
# in the step, the controller only warns (VELOCITY_LIMIT, JOINT_LIMIT): recorded, not judged.
title: set-point jump, r by 0.2 m at once in free space (exp. 4, recorded)
spec: ../cylinder_lwr.yaml
modes: {cyl.h: position, cyl.theta: position}
duration: 9.0
setpoints:
  cyl.theta:
    - {move: 2.0, start: 0.0, duration: 2.0}
    - {move: 1.0, start: 4.0, duration: 5.0}
  cyl.r:
    - {hold: -0.24938, at: 6.0}
windows: {jump: [6.0, 9.0]}
metrics:
  - {kind: joint_rate, window: jump}
  - {kind: status_steps, bits: [VELOCITY_LIMIT], window: jump}
  - {kind: status_steps, bits: [JOINT_LIMIT], window: jump}
  - {kind: joint_margin, window: jump}
  - {kind: held_steps, window: jump}
