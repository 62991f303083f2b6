# Issue 12's loss of contact (item 7; docs/scenarios.md): experiment 6 in contact with the table
# (h in force, the approach 2 mm above it), then the LWR's table is taken away. Without a travel
# bound the tool runs on at the eq. 28 damper speed with status 0 (contact_lost_unbounded.yaml);
# with h's search distance of 50 mm (cylinder_lwr_search.yaml) it stops at y_d - 50 mm and says
# CONTACT_LOST until the end.
title: loss of contact, table removed under the force-controlled tool (exp. 6)
spec: ../cylinder_lwr_search.yaml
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
  - {kind: travel_excess, output: cyl.h, window: gone, bound: {below: 0.5}}
  - {kind: output_travel, output: cyl.h, window: gone, bound: {relative: 0.05},
     note: "(to the band's edge)"}
  - {kind: contact_lost_time, output: cyl.h, window: gone, bound: {relative: 0.1},
     note: "(eq. 28 to the edge)"}
  - {kind: status_steps, bits: [CONTACT_LOST], share: true, window: [10.0, 11.0],
     bound: {above: 99.99}, note: "(every step, said until the end)"}
  - {kind: held_steps, window: gone, bound: {below: 1}, note: "(a warning, the steps taken)"}
