# expect: column 't': 3 s is outside the run
# expect-line: 4 theta_long.csv
# a CSV that goes on after the run
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
setpoints:
  cyl.theta:
    - {csv: data/theta_long.csv, column: theta}
