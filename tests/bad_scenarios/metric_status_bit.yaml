# expect: metrics[0].bit: unknown status bit 'CONTACT_GONE'
# expect-line: 7
# a status bit the controller does not have
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: status_steps, bit: CONTACT_GONE}
