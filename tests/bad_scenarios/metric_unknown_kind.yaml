# expect: metrics[0].kind: unknown metric 'overshoot'
# expect-line: 7
# a metric kind that does not exist
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: overshoot, output: cyl.h}
