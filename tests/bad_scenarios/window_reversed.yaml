# expect: windows.backwards: [3, 2] is not a window of the run
# expect-line: 6
# a window that ends before it starts
spec: ../../specs/cylinder_lwr.yaml
duration: 10.0
windows: {backwards: [3.0, 2.0]}
