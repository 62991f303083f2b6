# expect: metrics[0].bound.ratio: [3.2, 1]
# expect-line: 8
# a ratio to the prediction that leaves nothing
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: force_deviation, output: h, source: contact,
     bound: {ratio: [3.2, 1.0]}}
