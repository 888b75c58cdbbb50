name: plant2
description: >-
  Two-stage 3D tensegrity manipulator (paper Fig. 6, Sec. 8 Plant 2): three single-bar 3D chains
  (stage 1, ball-jointed at p_111, p_211, p_311 on a triangle in z = 0) and three free bars (stage 2),
  n = 21, zero gravity, 30 tendons (docs/plant2.md).
gravity: [0.0, 0.0, 0.0]
bodies:
  - {type: chain, name: s1, base: [0.0000, 0.6000, 0.0000], planar: false,
     bars: [{name: bar, length: 1.023, mass: 1.0, com: 0.5115}]}
  - {type: chain, name: s2, base: [-0.5196, -0.3000, 0.0000], planar: false,
     bars: [{name: bar, length: 1.023, mass: 1.0, com: 0.5115}]}
  - {type: chain, name: s3, base: [0.5196, -0.3000, 0.0000], planar: false,
     bars: [{name: bar, length: 1.023, mass: 1.0, com: 0.5115}]}
  - {type: free_bar, name: f1, length: 1.006, mass: 0.8, planar: false}
  - {type: free_bar, name: f2, length: 1.006, mass: 0.8, planar: false}
  - {type: free_bar, name: f3, length: 1.006, mass: 0.8, planar: false}
anchors:
  - {name: g1, position: [-0.8660, 0.5000, 0.0000]}
  - {name: g2, position: [-0.0000, -1.0000, 0.0000]}
  - {name: g3, position: [0.8660, 0.5000, 0.0000]}
tendon_defaults: {f_y: 100.0, t_min: 0.0}
tendons:
  # v1: stage-1 vertical: base of chain i+1 to tip of chain i
  - {name: v11, nodes: [s2.base, s1.bar.tip]}
  - {name: v12, nodes: [s3.base, s2.bar.tip]}
  - {name: v13, nodes: [s1.base, s3.bar.tip]}
  # tt: stage-1 top triangle
  - {name: tt1, nodes: [s1.bar.tip, s2.bar.tip]}
  - {name: tt2, nodes: [s2.bar.tip, s3.bar.tip]}
  - {name: tt3, nodes: [s3.bar.tip, s1.bar.tip]}
  # uu: stage-2 top triangle
  - {name: uu1, nodes: [f1.tip, f2.tip]}
  - {name: uu2, nodes: [f2.tip, f3.tip]}
  - {name: uu3, nodes: [f3.tip, f1.tip]}
  # v2: stage-2 vertical: tail of free bar i to tip of free bar i+1
  - {name: v21, nodes: [f1.tail, f2.tip]}
  - {name: v22, nodes: [f2.tail, f3.tip]}
  - {name: v23, nodes: [f3.tail, f1.tip]}
  # s0: saddle: stage-1 tip i to free-bar tail i
  - {name: s01, nodes: [s1.bar.tip, f1.tail]}
  - {name: s02, nodes: [s2.bar.tip, f2.tail]}
  - {name: s03, nodes: [s3.bar.tip, f3.tail]}
  # s1: saddle: stage-1 tip i to free-bar tail i+1
  - {name: s11, nodes: [s1.bar.tip, f2.tail]}
  - {name: s12, nodes: [s2.bar.tip, f3.tail]}
  - {name: s13, nodes: [s3.bar.tip, f1.tail]}
  # dB: diagonal: free-bar tail i down to base i
  - {name: dB1, nodes: [f1.tail, s1.base]}
  - {name: dB2, nodes: [f2.tail, s2.base]}
  - {name: dB3, nodes: [f3.tail, s3.base]}
  # dA: diagonal: free-bar tail i down to ground anchor g_i
  - {name: dA1, nodes: [f1.tail, g1]}
  - {name: dA2, nodes: [f2.tail, g2]}
  - {name: dA3, nodes: [f3.tail, g3]}
  # tu: stage-1 tip i up to free-bar tip i
  - {name: tu1, nodes: [s1.bar.tip, f1.tip]}
  - {name: tu2, nodes: [s2.bar.tip, f2.tip]}
  - {name: tu3, nodes: [s3.bar.tip, f3.tip]}
  # ll: stage-2 bottom triangle
  - {name: ll1, nodes: [f1.tail, f2.tail]}
  - {name: ll2, nodes: [f2.tail, f3.tail]}
  - {name: ll3, nodes: [f3.tail, f1.tail]}
# q = [s1.theta, s1.phi, s2.theta, s2.phi, s3.theta, s3.phi, f1.(x, y, z, theta, phi), f2.(...), f3.(...)]
# Prestressed rest configurations A -> B (every coordinate moves by 0.04); checked at 200 samples:
# rank G = 21 (sigma_min >= 0.146), prestress LP margin >= 27.1 N, least-squares
# rest tensions >= 21.9 N inside [0, 100] N, bar-bar clearance >= 0.069 m.
q0: [-1.7524, -0.4330, 0.3760, -0.4330, 2.4744, -0.4748, -0.0725, 0.0325, 0.5117, -1.0025, -0.9117, 0.0168, -0.1091, 0.5114, 1.0873, -0.8695, 0.0402, 0.0939, 0.5115, 3.1838, -0.8722]
path:
  type: waypoints
  q:
    - [-1.7524, -0.4330, 0.3760, -0.4330, 2.4744, -0.4748, -0.0725, 0.0325, 0.5117, -1.0025, -0.9117, 0.0168, -0.1091, 0.5114, 1.0873, -0.8695, 0.0402, 0.0939, 0.5115, 3.1838, -0.8722]
    - [-1.7124, -0.4730, 0.3360, -0.4730, 2.4344, -0.4348, -0.1125, -0.0075, 0.4717, -0.9625, -0.8717, 0.0568, -0.0691, 0.4714, 1.1273, -0.9095, 0.0802, 0.0539, 0.4715, 3.2238, -0.9122]
allocation: least_squares
