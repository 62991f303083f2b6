# expect: metrics[0].since: 0.5 s is outside the window [1.0, 3.0]
# expect-line: 7
# a settling time measured from outside its window
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
metrics:
  - {kind: settling_time, output: cyl.h, tolerance: 0.5, window: [1.0, 3.0], since: 0.5}
