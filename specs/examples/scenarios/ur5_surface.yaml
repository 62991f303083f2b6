# The UR5 of ../ur5_surface.yaml rolls along the top of the pipe pressing on it in impedance:
# r (the distance from the pipe's axis) in impedance with w = 0.9, its set-point 15 mm inside
# the surface, so the roller presses with the stiffness of eq. 27 times that depth (about 10 N),
# while s moves along the pass of ../ur5_surface_path.csv (0.30 to 0.60 m) in position. The
# pipe is a contact surface (a cylinder of radius 0.09 m along the object's x, clear of the
# robot's base) on its soft
# mounts (the spec's compliance), a roller: little friction. The metric: the stiffness the
# robot shows along the surface's normal, measured from the true contact force and the
# displacement of r from its set-point, against eq. 27 evaluated along the pass (𝔆_y changes
# with the configuration), block by block: a contact's force is right on average, not at each
# physics step.
title: UR5 rolling along a pipe in impedance
spec: ../ur5_surface.yaml
modes: {pipe.r: "impedance:0.9"}
sensing: estimated
duration: 20.0
environment:
  surfaces:
    - object: pipe
      shape: cylinder
      size: [0.09, 0.25]             # radius, half length [m]: s from 0.25 to 0.75 m
      offset: {xyz: [0.5, 0, 0], rpy: [0, 1.5708, 0]}   # its axis along the object's x
      friction: 0.02
setpoints:
  pipe.r:
    - {move: 0.075, start: 0.0, duration: 1.5}
  pipe.s:
    - {move: 0.30, start: 2.0, duration: 2.0}
    - {move: 0.60, start: 5.0, duration: 12.0}   # 33 mm/s between 8 and 14 s
windows: {pass: [8.0, 14.0], end: [18.0, 20.0]}   # pass: the move's constant speed
metrics:
  - {kind: stiffness, output: pipe.r, window: pass, along: true, every: 0.5,
     bound: {relative: 0.10},
     name: "normal stiffness along the pass, in 0.5 s blocks, against eq. 27 (the block furthest from it)"}
  - {kind: stiffness, output: pipe.r, window: end, bound: {relative: 0.10},
     name: normal stiffness at rest at s = 0.60 m (eq. 27)}
  - {kind: force, output: pipe.r, source: contact, window: pass, stat: mean,
     name: mean normal force the roller exerts along the pass}
  - {kind: error, output: pipe.s, window: pass, unit: mm, name: max tracking error of s}
  - {kind: error, output: pipe.s, window: end, unit: mm, target: 0, bound: {below: 1},
     name: error of s at rest}
