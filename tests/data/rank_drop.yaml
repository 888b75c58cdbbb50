name: rank_drop
description: Fig. 2 system 2 rotated through theta = 0, where both tendons are colinear with the bar and G = 0.
gravity: [0, 0, 0]
bodies:
  - type: chain
    name: arm
    base: [0, 0, 0]
    planar: true
    bars:
      - {name: link, length: 0.8660254037844386, mass: 1.0}
anchors:
  - {name: left, position: [-0.5, 0, 0]}
  - {name: right, position: [0.5, 0, 0]}
tendon_defaults: {f_y: 100}
tendons:
  - {name: t1, nodes: [left, arm.link.tip]}
  - {name: t2, nodes: [right, arm.link.tip]}
path:
  type: expression
  q: ["-0.5 + s"]
