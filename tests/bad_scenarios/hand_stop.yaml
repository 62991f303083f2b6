# expect: hands[0].stop: 4 s is not after the start (5 s)
# expect-line: 7
# a hand that lets go before it grabs
spec: ../../specs/cylinder_lwr.yaml
duration: 8.0
hands:
  - {start: 5.0, stop: 4.0, velocity: [0, 0.05, 0], stiffness: 300, damping: 20}
