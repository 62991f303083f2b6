# expect: setpoints.cyl.hh: 'cyl.hh' names no output of spec 'cylinder_lwr'
# expect-line: 8
# an output the spec does not have
title: unknown output
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
setpoints:
  cyl.hh:
    - {move: -0.1, start: 0.0, duration: 1.0}
