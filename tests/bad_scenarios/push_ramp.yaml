# expect: pushes[0].ramp: -0.3 s is out of range
# expect-line: 7
# a push that ramps up in negative time
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
pushes:
  - {start: 0.5, ramp: -0.3, hold: 1.0, release: 0.3, force: [0, 10, 0]}
