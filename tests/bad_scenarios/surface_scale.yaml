# expect: environment.surfaces[0].compliance_scale: 0.0 is not a scale
# expect-line: 8
# a compliance scale of zero
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
environment:
  surfaces:
    - {object: cylinder, compliance_scale: 0}
