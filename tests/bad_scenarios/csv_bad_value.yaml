# expect: column 'theta': 'one' is not a finite number
# expect-line: 4 theta_bad_value.csv
# a CSV with a value that is no number
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
setpoints:
  cyl.theta:
    - {csv: data/theta_bad_value.csv, column: theta}
