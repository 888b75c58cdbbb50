name: infeasible_gravity
description: A horizontal link under gravity whose tendons (f_y = 1 N on a 0.1 m pulley) cannot hold it.
gravity: [0, -9.81, 0]
bodies:
  - type: chain
    name: arm
    base: [0, 0, 0]
    planar: true
    bars:
      - {name: link, length: 1.0, mass: 1.0}
tendon_defaults: {f_y: 1.0}
tendons:
  - {name: t1, pulleys: [{joint: arm.link, radius: 0.1}]}
  - {name: t2, pulleys: [{joint: arm.link, radius: -0.1}]}
path:
  type: expression
  q: ["-0.5 + s"]
