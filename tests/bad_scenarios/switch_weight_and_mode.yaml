# expect: switches[0]: expected one of weight, mode
# expect-line: 7
# a weight and a mode at once
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
switches:
  - {at: 1.0, output: cyl.h, weight: 1.0, mode: force}
