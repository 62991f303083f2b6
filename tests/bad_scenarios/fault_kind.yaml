# expect: faults[0].kind: unknown fault 'freeze'
# expect-line: 7
# a fault that does not exist
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
faults:
  - {signal: q, kind: freeze, start: 1.0, stop: 1.1}
