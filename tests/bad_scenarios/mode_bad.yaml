# expect: modes.cyl.h: impedance needs 0 < w < 1, got 2
# expect-line: 6
# an impedance weight of 2
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
modes: {cyl.h: "impedance:2"}
