# expect: environment.surfaces[0].object: 'table' is no object of spec 'cylinder_lwr'
# expect-line: 7
# a surface on an object the spec does not have
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
environment:
  surfaces: [table]
