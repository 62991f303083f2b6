# expect: faults[0].surface: 'wall' is not a surface of this scenario
# expect-line: 7
# a loss of contact with a surface neither the scenario nor the plant (the LWR: its table) has
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
faults:
  - {surface: wall, kind: remove, start: 1.0, stop: 2.0}
