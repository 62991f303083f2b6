# expect: experimnt: unknown key
# expect-line: 6
# a key the format does not have
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
experimnt: 3
