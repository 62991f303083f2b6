# expect: metrics[0].every: blocks without along: true
# expect-line: 7
# blocks without along
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
metrics:
  - {kind: stiffness, output: cyl.h, window: [1.0, 3.0], every: 0.5}
