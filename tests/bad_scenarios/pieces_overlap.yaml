# expect: setpoints.cyl.theta[1]: starts at 3 s, before the previous piece ends (4 s)
# expect-line: 9
# a piece that starts before the previous one ends
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
setpoints:
  cyl.theta:
    - {move: 2.0, start: 0.0, duration: 4.0}
    - {move: 1.0, start: 3.0, duration: 2.0}
