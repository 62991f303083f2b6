# The Panda of ../panda_two_task.yaml moves its tool 8 cm forward over the table and back in
# position, its posture on joints 1 and 3 held in impedance; then a person pushes the tool
# sideways with 10 N: the tool holds its place (x, y, z, yaw, pitch in position) and the two
# posture joints give way as eq. 26 says (w = 0.5: y − y_d = 𝔆_y f), and return after the push.
title: Panda holding its tool while its posture gives way to a push
spec: ../panda_two_task.yaml
sensing: estimated
duration: 16.0
setpoints:
  tool.x:
    - {move: 0.08, start: 0.5, duration: 2.0}
    - {move: 0.0, start: 3.0, duration: 2.0}
pushes:
  - {start: 6.0, ramp: 0.3, hold: 5.5, release: 0.3, force: [0, 10, 0]}
# push: 4 s into it (the posture's time constant 1/((1 − w) K_p) is 1 s); back: after it
windows: {move: [0.5, 5.0], still: [5.5, 6.0], push: [10.3, 11.8], back: [12.2, 16.0]}
metrics:
  - {kind: tool_error, window: move, name: max tool position error during the move}
  - {kind: tool_error, window: still, target: 0, bound: {below: 0.5},
     name: tool position error after the move}
  - {kind: tool_error, window: push, target: 0, bound: {below: 1},
     name: max tool position error under the push}
  - {kind: static_displacement, output: posture.joint:panda_joint1, window: push,
     bound: {relative: 0.10}, name: static displacement of joint 1 under the push (eq. 26)}
  - {kind: static_displacement, output: posture.joint:panda_joint3, window: push,
     bound: {relative: 0.10}, name: static displacement of joint 3 under the push (eq. 26)}
  - {kind: time_constant, output: posture.joint:panda_joint1, window: back,
     bound: {relative: 0.25}, name: return time constant of joint 1 after the push (eq. 25)}
  - {kind: time_constant, output: posture.joint:panda_joint3, window: back,
     bound: {relative: 0.25}, name: return time constant of joint 3 after the push (eq. 25)}
