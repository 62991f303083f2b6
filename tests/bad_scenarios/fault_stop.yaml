# expect: faults[0].stop: 1 s is not after the start (2 s)
# expect-line: 7
# a fault that stops before it starts
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
faults:
  - {signal: q, kind: hold, start: 2.0, stop: 1.0}
