name: singular_switch
description: >
  A dynamic singularity on the MVC (Pham's TOPP; notes/algorithms.md). A planar two-link arm
  (1 m, 1 kg bars, gravity -9.81 in the plane of motion) with torque limits |tau| <= [30, 15]
  N m follows a joint path whose shoulder angle turns back, q1 = -1.2 + 0.8 sin(pi s), while the
  elbow opens, q2 = 0.3 + 1.5 s. The coefficient of a in the shoulder-torque rows,
  m_s_1(s) = (M q')_1, crosses zero near s = 0.508 exactly where those rows bound the MVC:
  there the MVC has its minimum with a kink, b* = -C_i / B_i, and the optimal profile passes
  through it (a singular switch point, left along the L'Hopital slope). Rest to rest.
gravity: [0, -9.81, 0]
bodies:
  - type: chain
    name: arm
    base: [0, 0, 0]
    planar: true
    bars:
      - {name: l1, length: 1.0, mass: 1.0}
      - {name: l2, length: 1.0, mass: 1.0}
path:
  type: expression
  q: ["-1.2 + 0.8*sin(pi*s)", "0.3 + 1.5*s"]
limits:
  tau: [30, 15]
sdot_start: 0.0
sdot_end: 0.0
