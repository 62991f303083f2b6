# Issue 11, experiment 7 (the joint limits; the scenario format: docs/scenarios.md): exp. 4's
# moves made ten times faster, so that the joints reach their velocity limits. The controller
# (solver.limits: on) slows the task down along the same direction: the tool goes round the
# same circle (h and r held) more slowly, no limit is crossed, TASK_SCALED while it is slowed.
title: exp. 4's moves ten times faster (theta from 2 to 1 rad in 0.5 s), limits on
spec: ../cylinder_lwr.yaml
modes: {cyl.h: position, cyl.theta: position}
sensing: estimated
duration: 12.0
setpoints:
  cyl.theta:
    - {move: 2.0, start: 0.0, duration: 0.2}
    - {move: 1.0, start: 4.0, duration: 0.5}
windows: {move: [4.0, 9.0], steady: [11.0, 12.0]}
metrics:
  - {kind: status_steps, bits: [TASK_SCALED], share: true, window: move, bound: {above: 0},
     name: "share of the move's steps slowed down (TASK_SCALED)",
     note: (the move is too fast for the joints)}
  - {kind: status_steps, bits: [TASK_SCALED, SATURATED], window: steady, bound: {below: 1},
     name: steps slowed down or saturated once θ has arrived}
  # the tool on the circle: h and r at their set-points. What is left is the plant's joint
  # impedance lagging behind q_cmd at the joints' top speed (52 and 80 mm with limits off, the
  # joints commanded faster); a robot that follows q_cmd exactly stays within 1 mm
  # (tests/model/test_limits_wired.py)
  - {kind: error, output: cyl.h, window: move, unit: mm, bound: {below: 40},
     name: "max error of h during the move (the tool on the circle)"}
  - {kind: error, output: cyl.r, window: move, unit: mm, bound: {below: 60},
     name: "max error of r during the move (the tool on the circle)"}
  - {kind: error, output: cyl.theta, window: move, name: max θ tracking error during the move}
  - {kind: tool_error, window: steady, target: 0, bound: {below: 1},
     name: steady-state tool error}
  - {kind: joint_rate}
  - {kind: joint_margin}
