# expect: setpoints.cyl.theta[0].accel: 0.7 is out of range
# expect-line: 8
# a trapezoid that accelerates for more than half of it
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
setpoints:
  cyl.theta:
    - {move: 2.0, start: 0.0, duration: 2.0, accel: 0.7}
