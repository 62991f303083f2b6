# expect: table_i.experiment: expected an integer, got the string 'seven'
# expect-line: 6
# a Table I row that is not a number
spec: ../../specs/cylinder_lwr.yaml
duration: 8.0
table_i: {experiment: seven}
