name: three_link_lift
description: >
  A three-link arm in the vertical x-y plane (gravity -9.81 m/s^2 along y) lifting its links
  from below the horizontal to above it. Six straight tendons on points of the bars (issue 24):
  t1, t2 from anchors above and below the base to link 1; t3, t4 from link 1 to link 2 and
  t5, t6 from link 2 to link 3, on either side of each joint. Gravity slows the lift and helps
  the stop: the time is 1.6349 s, against 0.7418 s with gravity [0, 0, 0], and the switch point
  moves from s = 0.513 to s = 0.772 (docs/spec.md, "What gravity changes").
gravity: [0, -9.81, 0]
bodies:
  - type: chain
    name: arm
    base: [0, 0, 0]
    planar: true
    bars:
      - {name: l1, length: 0.4, mass: 1.0,
         points: {pl: [0.2, 0.0, 0], dl: [0.35, 0.04, 0], dr: [0.35, -0.04, 0]}}
      - {name: l2, length: 0.35, mass: 0.8,
         points: {pl: [0.12, 0.04, 0], pr: [0.12, -0.04, 0], dl: [0.3, 0.03, 0], dr: [0.3, -0.03, 0]}}
      - {name: l3, length: 0.3, mass: 0.5, points: {pl: [0.12, 0.03, 0], pr: [0.12, -0.03, 0]}}
anchors:
  - {name: up, position: [0, 0.12, 0]}
  - {name: down, position: [0, -0.12, 0]}
tendon_defaults: {f_y: 200, t_min: 0}
tendons:
  - {name: t1, nodes: [up, arm.l1.pl]}
  - {name: t2, nodes: [down, arm.l1.pl]}
  - {name: t3, nodes: [arm.l1.dl, arm.l2.pl]}
  - {name: t4, nodes: [arm.l1.dr, arm.l2.pr]}
  - {name: t5, nodes: [arm.l2.dl, arm.l3.pl]}
  - {name: t6, nodes: [arm.l2.dr, arm.l3.pr]}
path:
  type: waypoints
  q: [[-1.0, -0.8, -0.6], [0.8, 1.1, 1.4]]   # absolute angles; joints 2 and 3 open by 0.1 rad
margin: 0.9
allocation: free
