# expect: environment.surfaces[0].shape: unknown shape 'torus'
# expect-line: 8
# a surface of a shape the plant cannot build
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
environment:
  surfaces:
    - {object: cylinder, shape: torus}
