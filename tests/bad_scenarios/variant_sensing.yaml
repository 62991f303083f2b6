# expect: variants[0]: unknown sensing 'ideal'
# expect-line: 6
# a variant with a sensing that does not exist
spec: ../../specs/cylinder_lwr.yaml
duration: 8.0
variants: [ideal]
