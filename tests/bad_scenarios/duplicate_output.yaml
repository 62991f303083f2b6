# expect: setpoints.h: the same output as 'cyl.h'
# expect-line: 9
# the same output twice, by its label and its short name
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
setpoints:
  cyl.h:
    - {move: -0.1, start: 0.0, duration: 1.0}
  h:
    - {move: -0.2, start: 2.0, duration: 1.0}
