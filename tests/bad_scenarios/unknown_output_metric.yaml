# expect: metrics[0].output: 'q3' names no output of spec 'cylinder_lwr'
# expect-line: 7
# a metric of an output the spec does not have
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: error, output: q3}
