# expect: csv: cannot read
# expect-line: 8
# a CSV that is not there
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
setpoints:
  cyl.theta:
    - {csv: data/nowhere.csv}
