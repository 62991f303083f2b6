# expect: modes.cyl.z: 'cyl.z' names no output of spec 'cylinder_lwr'
# expect-line: 6
# a mode override of an output the spec does not have
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
modes: {cyl.z: force}
