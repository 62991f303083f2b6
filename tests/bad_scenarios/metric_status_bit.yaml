# expect: metrics[0].bits[0]: unknown status bit 'CONTACT_GONE'
# expect-line: 7
# a status bit the controller does not have
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: status_steps, bits: [CONTACT_GONE]}
