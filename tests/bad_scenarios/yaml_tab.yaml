# expect: yaml: syntax error: found character '\t' that cannot start any token
# expect-line: 7
# a tab in the indentation
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
setpoints:
	cyl.h: []
