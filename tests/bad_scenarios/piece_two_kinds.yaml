# expect: forces.cyl.h[0]: expected one of hold, move, csv, got hold, move
# expect-line: 8
# a piece that is a hold and a move at once
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
forces:
  cyl.h:
    - {hold: -1.0, move: -2.0, start: 1.0, duration: 1.0}
