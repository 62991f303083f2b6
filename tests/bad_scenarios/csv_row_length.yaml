# expect: csv: 3 fields, the header has 2
# expect-line: 3 theta_row_length.csv
# a CSV line with a field too many
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
setpoints:
  cyl.theta:
    - {csv: data/theta_row_length.csv, column: theta}
