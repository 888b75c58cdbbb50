name: plant1
description: Two planar double-link arms joined by 6 tendons (paper Fig. 5, Sec. 8 Plant 1). Gravity is along z, orthogonal to the plane of motion (g = 0 in-plane). The path joins two prestressed rest configurations; b2 and b4 cross like the bars of a planar tensegrity X (they lie in parallel planes).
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
    base: [2.0, 0, 0]
    planar: true
    bars:
      - {name: b3, length: 1.0, mass: 1.0, com: 0.5}
      - {name: b4, length: 0.8, mass: 0.6, com: 0.4}
tendon_defaults: {f_y: 100}
tendons:
  - {name: t1, nodes: [arm1.base, arm2.b3.tip]}
  - {name: t2, nodes: [arm1.b1.tip, arm2.base]}
  - {name: t3, nodes: [arm1.b1.tip, arm2.b3.tip]}
  - {name: t4, nodes: [arm1.b2.tip, arm2.b3.tip]}
  - {name: t5, nodes: [arm1.b1.tip, arm2.b4.tip]}
  - {name: t6, nodes: [arm1.b2.tip, arm2.b4.tip]}
# Rest configurations A -> B (absolute angles [theta1, theta2, theta3, theta4]); along the straight
# joint-space segment G (4 x 6) has full row rank (sigma_min >= 0.29) and a prestress G t = 0 exists
# with every tension at least 35 N inside [0, 100] N (LP margin, 200 samples); the least-squares
# tensions t = (I - G^+ G) t_d at rest stay >= 30 N inside the bounds (tests/test_plants.py).
q0: [0.702, 0.532, 2.29, 2.975]
path:
  type: waypoints
  q:
    - [0.702, 0.532, 2.29, 2.975]
    - [0.852, 0.166, 2.44, 2.609]
allocation: least_squares
