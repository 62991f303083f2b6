# expect: duration: missing required key
# expect-line: 4
# no duration
spec: ../../specs/cylinder_lwr.yaml
title: forever
