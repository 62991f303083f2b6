# expect: metrics[0].bound: no bound given
# expect-line: 7
# a bound without a bound
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: error, output: cyl.h, bound: {}}
