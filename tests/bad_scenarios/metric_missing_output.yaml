# expect: metrics[0].output: missing required key
# expect-line: 7
# an error metric without its output
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: error, window: [0.5, 1.5]}
