# expect: metrics[0].along: unknown key
# expect-line: 7
# a key that an error metric does not take
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: error, output: cyl.h, along: true}
