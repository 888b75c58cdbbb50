name: plant1
description: Two planar double-link arms joined by 6 tendons (paper Fig. 5, Sec. 8 Plant 1).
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
q0: [1.2, 0.3, 1.94, 2.84]
