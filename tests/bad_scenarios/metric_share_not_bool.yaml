# expect: metrics[0].share: expected true or false
# expect-line: 7
# share is true or false
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: status_steps, bits: [CONTACT_LOST], share: 100}
