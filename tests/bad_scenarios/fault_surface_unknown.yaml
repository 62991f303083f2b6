# expect: faults[0].surface: 'table' is not a surface of this scenario
# expect-line: 7
# a loss of contact with a surface the scenario does not have
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
faults:
  - {surface: table, kind: remove, start: 1.0, stop: 2.0}
