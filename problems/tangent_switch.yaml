name: tangent_switch
description: >
  Tangent switch points (Slotine & Yang). Two joints follow q1 = s + 0.12 sin(2 pi s),
  q2 = s - 0.12 sin(2 pi s) with |qddot_i| <= 1 rad/s^2 (the bars only supply the
  coordinates; no tendons or torque limits). The acceleration rows of the two joints bound
  the MVC, which has smooth valleys at s = 0.25 and 0.75 (where |q''| peaks) and no row
  coefficient q_i' ever vanishes (q_i' >= 1 - 0.24 pi > 0), so there is no singular point:
  the forward profile meets the MVC before each valley and the switch points are the
  tangent points of the maximum-acceleration field with the MVC. Rest to rest.
gravity: [0, 0, 0]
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
  q: ["s + 0.12*sin(2*pi*s)", "s - 0.12*sin(2*pi*s)"]
limits:
  qddot: [1.0, 1.0]
sdot_start: 0.0
sdot_end: 0.0
