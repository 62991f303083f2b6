# expect: metrics[0].output: h has no travel bound in spec 'cylinder_lwr'
# expect-line: 7
# a travel metric of an output the spec gives no travel (cylinder_lwr_search.yaml does)
spec: ../../specs/cylinder_lwr.yaml
duration: 2.0
metrics:
  - {kind: travel_excess, output: h, bound: {below: 0.5}}
