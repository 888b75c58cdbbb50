# best candidate of a tot sweep: key b9f8a60d220b9ed2, duration 0.184656095 s (reachability, N = 1000)
# anchors.1.position.0,-anchors.0.position.0 = 1.73205081
name: fig2_system2
description: 'Paper Fig. 2, system 2: a single link of length a = sqrt(3)/2 pivoting at the origin, its
  tip tied by two straight tendons to anchors at distance b = 1/2 on either side of the pivot, G_2 = a
  [e sin(theta)/sqrt(c_1), -e sin(theta)/sqrt(c_2)] (the paper''s sign convention is the opposite: there
  G = +dL/dq). Definition 1 bounds 0 <= t <= f_y. The path rotates the link by 90 degrees, away from theta
  = 0 and pi where G drops rank.

  '
gravity: [0, 0, 0]
bodies:
- type: chain
  name: arm
  base: [0, 0, 0]
  planar: true
  bars:
  - {name: link, length: 0.8660254037844386, mass: 1.0, com: 0.4330127018922193}
anchors:
- name: left
  position: [-1.7320508075688772, 0, 0]
- name: right
  position: [1.7320508075688772, 0, 0]
tendon_defaults: {f_y: 100, t_min: 0}
tendons:
- name: t1
  nodes: [left, arm.link.tip]
- name: t2
  nodes: [right, arm.link.tip]
path:
  type: expression
  q: [pi/6 + (pi/2) * s]
allocation: free
margin: 1.0
limits: {}
sdot_start: 0.0
sdot_end: 0.0
