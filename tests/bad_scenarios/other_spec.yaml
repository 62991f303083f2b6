# expect: spec: this scenario is written for spec 'cylinder_lwr'
# expect-line: 5
# run-with: ../../specs/examples/panda_press.yaml
# a scenario for the cylinder spec run on the Panda's
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
