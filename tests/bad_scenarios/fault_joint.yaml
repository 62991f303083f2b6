# expect: faults[0].joints: 'lwr_joint_8' is not a joint of the robot chain
# expect-line: 7
# a fault on a joint the robot does not have
spec: ../../specs/cylinder_lwr.yaml
duration: 4.0
faults:
  - {signal: tau_ext, kind: nan, start: 1.0, stop: 1.1, joints: [lwr_joint_8]}
