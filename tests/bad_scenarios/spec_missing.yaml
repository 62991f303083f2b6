# expect: spec: no such file
# expect-line: 4
# a spec that is not there
spec: ../../specs/no_such_spec.yaml
duration: 2.0
