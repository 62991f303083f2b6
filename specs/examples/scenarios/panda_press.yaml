# The Panda of ../panda_press.yaml presses its pad 10 N down on the table's rubber mat, the
# table a contact surface at the spec's object pose with the spec's compliance (5 kN/m normal,
# 1.7 kN/m in shear). The pad comes down in position to 2 mm above the mat (z in position for
# the approach), then z switches to force and τ_z,d ramps to −10 N in 1 s (the robot pushes
# down along the table's +z); x, y and the orientation stay in position throughout.
title: Panda pressing 10 N on a compliant table
spec: ../panda_press.yaml
modes: {press.z: position}
sensing: estimated
duration: 8.0
environment:
  surfaces:
    - {object: table, shape: box, size: [0.3, 0.3, 0.05], friction: 0.5}
setpoints:
  press.z:
    - {move: 0.002, start: 0.0, duration: 1.0}
switches:
  - {at: 1.0, output: press.z, mode: force}
forces:
  press.z:
    - {move: -10.0, start: 1.0, duration: 1.0}
windows: {press: [1.0, 8.0], after: [3.0, 8.0]}
metrics:
  - {kind: settling_time, output: press.z, source: contact, tolerance: 0.5, window: press,
     bound: {below: 2.0}, name: time from the switch until the contact force stays within 0.5 N of 10 N}
  - {kind: force_error, output: press.z, source: contact, window: after, stat: rms,
     target: 0, bound: {below: 0.5}, name: RMS error of the contact force after that (3 s to the end)}
  - {kind: force_error, output: press.z, window: after, stat: rms, target: 0,
     name: RMS error of the controller's τ_z (3 s to the end)}
  - {kind: force, output: press.x, source: contact, window: after, stat: max,
     name: largest tangential force along x while pressing (friction against the x position loop)}
  - {kind: error, output: press.x, window: press, unit: mm,
     name: max error of the pad along x as it touches down (the mat shears)}
  - {kind: error, output: press.x, window: after, unit: mm, target: 0, bound: {below: 0.5},
     name: max error of the pad along x while pressing (3 s to the end)}
  - {kind: error, output: press.y, window: press, unit: mm, target: 0, bound: {below: 1},
     name: max error of the pad along y while pressing}
  - {kind: error, output: press.pitch, window: press, unit: deg, target: 0, bound: {below: 0.5},
     name: max error of the pad's pitch while pressing}
