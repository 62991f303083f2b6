# expect: metrics[0].source: unknown source 'applied'
# expect-line: 7
# a force error against a source it cannot have
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: force_error, output: cyl.h, source: applied}
