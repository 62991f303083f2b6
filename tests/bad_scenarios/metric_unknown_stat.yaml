# expect: metrics[0].stat: unknown statistic 'median'
# expect-line: 7
# a statistic that does not exist
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: error, output: cyl.h, stat: median}
