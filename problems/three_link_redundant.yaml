name: three_link_redundant
description: >
  A redundant task path: a planar three-link pulley arm (links 1 m, 0.5 kg, gravity normal to the
  plane) whose tip follows an (x, y) path, two task coordinates for three joints. The joint path
  is resolved by tot's rule for redundant task paths: closed-loop minimum-norm joint velocity
  with a posture term pulling toward `posture` (docs/spec.md, tot/path/redundant.py). Six
  tendons run over joint pulleys (radius 0.05 m) like the two-link manipulator's: t1, t2 drive
  the shoulder; t3, t4 the elbow (over a shoulder idler); t5, t6 the wrist (over both idlers).
  Tensions 0..100 N, least-squares allocation, margin 0.9.
gravity: [0, 0, -9.81]
bodies:
  - type: chain
    name: arm
    base: [0, 0, 0]
    planar: true
    bars:
      - {name: l1, length: 1.0, mass: 0.5}
      - {name: l2, length: 1.0, mass: 0.5}
      - {name: l3, length: 1.0, mass: 0.5}
tendon_defaults: {f_y: 100, t_min: 0}
tendons:
  - {name: t1, pulleys: [{joint: arm.l1, radius: 0.05}], rest_length: 1.0}
  - {name: t2, pulleys: [{joint: arm.l1, radius: -0.05}], rest_length: 1.0}
  - {name: t3, pulleys: [{joint: arm.l1, radius: 0.05}, {joint: arm.l2, radius: 0.05}], rest_length: 2.0}
  - {name: t4, pulleys: [{joint: arm.l1, radius: -0.05}, {joint: arm.l2, radius: -0.05}], rest_length: 2.0}
  - {name: t5, pulleys: [{joint: arm.l1, radius: 0.05}, {joint: arm.l2, radius: 0.05}, {joint: arm.l3, radius: 0.05}], rest_length: 3.0}
  - {name: t6, pulleys: [{joint: arm.l1, radius: -0.05}, {joint: arm.l2, radius: -0.05}, {joint: arm.l3, radius: -0.05}], rest_length: 3.0}
path:
  type: task
  node: arm.l3.tip
  r: ["1.2 + 0.8*s", "1.4 - 0.4*sin(pi*s)"]
  q_seed: [0.3, 1.2, 2.2]
  posture: [0.3, 1.2, 2.2]
  posture_gain: 2.0
allocation: least_squares
margin: 0.9
