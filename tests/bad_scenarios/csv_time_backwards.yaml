# expect: column 't': 1 s is not after the previous sample (2 s)
# expect-line: 4 theta_backwards.csv
# a CSV whose times go back
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
setpoints:
  cyl.theta:
    - {csv: data/theta_backwards.csv, column: theta}
