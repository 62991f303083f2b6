# expect: setpoints.cyl.theta[0].start: 11 s is outside the run
# expect-line: 8
# a move that starts after the run
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
setpoints:
  cyl.theta:
    - {move: 1.0, start: 11.0, duration: 1.0}
