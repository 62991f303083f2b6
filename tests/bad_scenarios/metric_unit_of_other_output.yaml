# expect: metrics[0].unit: 'mm' is not a unit of cyl.theta
# expect-line: 7
# millimetres of an angle
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: error, output: cyl.theta, unit: mm}
