# contact_lost.yaml with the plain cylinder spec (no travel bound on h): what issue 12 found, the
# tool running on at the eq. 28 damper speed, no status. Recorded, not judged.
title: loss of contact without a travel bound (exp. 6, recorded)
spec: ../cylinder_lwr.yaml
modes: {cyl.h: position, cyl.theta: position}
duration: 11.0
setpoints:
  cyl.h:
    - {move: -0.198, start: 0.0, duration: 2.5}
forces:
  cyl.h:
    - {hold: -1.0}
    - {move: -21.0, start: 6.0, duration: 5.0}
switches:
  - {at: 3.0, output: cyl.h, mode: force}
faults:
  - {surface: table, kind: remove, start: 5.0, stop: 11.0}
windows: {gone: [5.0, 11.0]}
metrics:
  - {kind: output_travel, output: cyl.h, window: gone}
  - {kind: status_steps, bits: [CONTACT_LOST], share: true, window: gone}
