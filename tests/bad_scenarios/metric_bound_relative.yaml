# expect: metrics[0].bound.relative: -0.1 is out of range
# expect-line: 7
# a negative relative bound
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: static_displacement, output: cyl.h, window: [0.5, 1.5], bound: {relative: -0.1}}
