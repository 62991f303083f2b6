# expect: switches[0].mode: an impedance switch needs its w
# expect-line: 7
# an impedance switch without its weight
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
switches:
  - {at: 1.0, output: cyl.h, mode: impedance}
