# expect: metrics[0].window: no window 'steady'
# expect-line: 8
# a metric in a window that is not named
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
windows: {push: [0.5, 3.0]}
metrics:
  - {kind: tool_error, window: steady}
