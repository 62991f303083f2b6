# expect: faults[0].value: 3 numbers for 7 joints
# expect-line: 7
# an offset of three numbers on seven joints
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
faults:
  - {signal: tau_ext, kind: offset, start: 1.0, stop: 1.002, value: [0, 30, 0]}
