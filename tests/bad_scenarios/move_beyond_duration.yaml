# expect: setpoints.cyl.theta[0].duration: ends at 13 s, after the run (10 s)
# expect-line: 8
# a move that would end after the run
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
setpoints:
  cyl.theta:
    - {move: 1.0, start: 8.0, duration: 5.0}
