# best candidate of a tot sweep: key 90b69ca9228acf42, duration 0.112447844 s (reachability, N = 1000)
# bodies.1.base.0 = 2.06
# bodies.1.base.1 = 0
name: plant1
description: Two planar double-link arms joined by 6 tendons (paper Fig. 5, Sec. 8 Plant 1). Gravity is
  along z, orthogonal to the plane of motion (g = 0 in-plane). The path joins two prestressed rest configurations;
  b2 and b4 cross like the bars of a planar tensegrity X (they lie in parallel planes).
gravity: [0, 0, -9.81]
bodies:
- type: chain
  name: arm1
  base: [0, 0, 0]
  planar: true
  bars:
  - {name: b1, length: 1.0, mass: 1.0, com: 0.5}
  - {name: b2, length: 0.8, mass: 0.6, com: 0.4}
- type: chain
  name: arm2
  base: [2.0599999999999996, 0.0, 0]
  planar: true
  bars:
  - {name: b3, length: 1.0, mass: 1.0, com: 0.5}
  - {name: b4, length: 0.8, mass: 0.6, com: 0.4}
anchors: []
tendon_defaults: {f_y: 100, t_min: 0.0}
tendons:
- name: t1
  nodes: [arm1.base, arm2.b3.tip]
- name: t2
  nodes: [arm1.b1.tip, arm2.base]
- name: t3
  nodes: [arm1.b1.tip, arm2.b3.tip]
- name: t4
  nodes: [arm1.b2.tip, arm2.b3.tip]
- name: t5
  nodes: [arm1.b1.tip, arm2.b4.tip]
- name: t6
  nodes: [arm1.b2.tip, arm2.b4.tip]
q0: [0.702, 0.532, 2.29, 2.975]
path:
  type: waypoints
  q:
  - [0.702, 0.532, 2.29, 2.975]
  - [0.852, 0.166, 2.44, 2.609]
  bc: not-a-knot
allocation: least_squares
margin: 1.0
limits: {}
sdot_start: 0.0
sdot_end: 0.0
