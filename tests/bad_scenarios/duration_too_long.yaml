# expect: duration: 3600 s is out of range (the log holds every step)
# expect-line: 5
# a run longer than the log can hold
spec: ../../specs/cylinder_lwr.yaml
duration: 3600
