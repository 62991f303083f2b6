# expect: faults[0].steps: 0 is out of range
# expect-line: 7
# a delay of no steps
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
faults:
  - {signal: q, kind: delay, start: 1.0, stop: 2.0, steps: 0}
