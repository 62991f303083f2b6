# expect: modes.cyl.h: unknown mode 'admittance'
# expect-line: 6
# a mode that does not exist
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
modes: {cyl.h: admittance}
