# expect: metrics[0].window: [1, 5] is not a window of the run
# expect-line: 7
# a metric's own window beyond the run
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
metrics:
  - {kind: tool_error, window: [1.0, 5.0]}
