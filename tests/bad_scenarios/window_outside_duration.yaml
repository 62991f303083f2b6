# expect: windows.late: [5, 12] is not a window of the run
# expect-line: 6
# a window that ends after the run
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
windows: {late: [5.0, 12.0]}
