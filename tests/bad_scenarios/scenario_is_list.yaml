# expect: scenario: expected a mapping, got a list
# expect-line: 4
# a list, not a mapping
- spec: ../../specs/cylinder_lwr.yaml
- duration: 4.0
