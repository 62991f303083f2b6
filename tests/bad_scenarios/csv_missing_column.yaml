# expect: column 'cyl.theta': not in the header
# expect-line: 2 theta_wrong_columns.csv
# a CSV without a column for the output
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
setpoints:
  cyl.theta:
    - {csv: data/theta_wrong_columns.csv}
