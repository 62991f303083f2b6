# expect: sensing: unknown sensing 'perfect'
# expect-line: 6
# a sensing that does not exist
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
sensing: perfect
