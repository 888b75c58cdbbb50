name: two_link_pulley
description: >
  The two-link pulley-driven planar manipulator of Fig. 1a and the Sec. 8 simulation. Four
  tendons run from base-mounted actuators over joint pulleys: t1, t2 wrap the shoulder pulley
  (radius 0.1 m) and end on link 1; t3, t4 pass over a shoulder idler (radius 0.1 m) and wrap
  the elbow pulley (radius 0.1 m) to end on link 2. Every row of G sums to zero, so
  e is in null(G) and the least-squares tensions (Corollary 2) are symmetric:
  t2 = f_y - t1, t4 = f_y - t3. Links 3.5 m, 0.1 kg (light carbon tubes); gravity normal to
  the plane. Tip path x = 4 (s - 0.5)^3, y = s + 5 (Sec. 8), elbow-down branch.
  Tensions 5 <= t <= 95 N: f_y = 100 N with margin delta = 0.9 (Theorem 1).
gravity: [0, 0, -9.81]
bodies:
  - type: chain
    name: arm
    base: [0, 0, 0]
    planar: true
    bars:
      - {name: l1, length: 3.5, mass: 0.1}
      - {name: l2, length: 3.5, mass: 0.1}
tendon_defaults: {f_y: 100, t_min: 0}
tendons:
  - {name: t1, pulleys: [{joint: arm.l1, radius: 0.1}], rest_length: 1.0}
  - {name: t2, pulleys: [{joint: arm.l1, radius: -0.1}], rest_length: 1.0}
  - {name: t3, pulleys: [{joint: arm.l1, radius: 0.1}, {joint: arm.l2, radius: 0.1}], rest_length: 2.0}
  - {name: t4, pulleys: [{joint: arm.l1, radius: -0.1}, {joint: arm.l2, radius: -0.1}], rest_length: 2.0}
path:
  type: task
  node: arm.l2.tip
  r: ["4*(s - 0.5)^3", "s + 5"]
  q_seed: [1.0, 2.2]
allocation: least_squares
margin: 0.9
