# expect: faults[0].signal: 'y_d' is not a measured input
# expect-line: 7
# a fault on something that is not measured
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
faults:
  - {signal: y_d, kind: nan, start: 1.0, stop: 1.1}
