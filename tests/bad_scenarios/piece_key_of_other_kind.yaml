# expect: forces.cyl.h[0].duration: not a key of a hold
# expect-line: 8
# a hold with a duration
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
forces:
  cyl.h:
    - {hold: -1.0, duration: 1.0}
