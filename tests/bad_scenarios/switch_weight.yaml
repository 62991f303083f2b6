# expect: switches[0]: w = 1.5 is outside [0, 1]
# expect-line: 7
# a weight outside [0, 1]
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
switches:
  - {at: 1.0, output: cyl.h, weight: 1.5}
