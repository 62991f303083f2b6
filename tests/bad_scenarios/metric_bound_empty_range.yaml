# expect: metrics[0].bound: above 2 and below 1 leave nothing
# expect-line: 7
# a bound that nothing meets
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: error, output: cyl.h, bound: {above: 2, below: 1}}
