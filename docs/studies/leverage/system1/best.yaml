# best candidate of a tot sweep: key 34e153ec91abb596, duration 0.0952312807 s (reachability, N = 1000)
# tendons.0.pulleys.0.radius,-tendons.1.pulleys.0.radius = 1.73205081
name: fig2_system1
description: 'Paper Fig. 2, system 1: a single link driven by two antagonistic tendons over a pulley of
  radius r = 1/10 at its joint, G_1 = r [1, -1]. Definition 1 bounds 0 <= t <= f_y. The path rotates the
  link by 90 degrees from rest to rest (bang-bang oracle T = 2 sqrt(J dtheta / (r f_y)) with J = m a^2
  / 3 about the joint).

  '
gravity: [0, 0, 0]
bodies:
- type: chain
  name: arm
  base: [0, 0, 0]
  planar: true
  bars:
  - {name: link, length: 0.8660254037844386, mass: 1.0, com: 0.4330127018922193}
anchors: []
tendon_defaults: {f_y: 100, t_min: 0}
tendons:
- name: t1
  pulleys:
  - {joint: arm.link, radius: 1.7320508075688772, angle: theta}
  rest_length: 1.0
- name: t2
  pulleys:
  - {joint: arm.link, radius: -1.7320508075688772, angle: theta}
  rest_length: 1.0
path:
  type: expression
  q: [pi/6 + (pi/2) * s]
allocation: free
margin: 1.0
limits: {}
sdot_start: 0.0
sdot_end: 0.0
