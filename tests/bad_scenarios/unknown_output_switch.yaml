# expect: switches[0].output: 'height' names no output of spec 'cylinder_lwr'
# expect-line: 7
# a weight switch of an output the spec does not have
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
switches:
  - {at: 1.0, output: height, weight: 1.0}
