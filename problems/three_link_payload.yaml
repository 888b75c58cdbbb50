name: three_link_payload
description: >
  problems/three_link_lift.yaml's arm lifting a 1 kg payload at its tip (payload: a point mass at
  a node, issue 24), with stronger tendons (f_y = 500 N; at 200 N the arm cannot even start
  from rest, as the pre-check says). The payload adds up to 9.81 N x 1.05 m = 10.3 N m to joint
  1's holding torque: gravity takes much of the tendons' box at rest, so the arm accelerates
  more weakly, for longer, and brakes later (gravity helps to stop). The time is 1.0993 s
  against 0.7654 s with gravity [0, 0, 0], and the switch point moves from s = 0.482 to
  s = 0.716 (docs/spec.md, "What gravity changes"; tests/test_lift.py).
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
payload: {node: arm.l3.tip, mass: 1.0}
anchors:
  - {name: up, position: [0, 0.12, 0]}
  - {name: down, position: [0, -0.12, 0]}
tendon_defaults: {f_y: 500, t_min: 0}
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
