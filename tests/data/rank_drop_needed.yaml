name: rank_drop_needed
description: >
  Two links (absolute angles), t1 and t2 from fixed anchors to the elbow, t3 from the base to
  the tip: at s = 1/2 the bars are colinear, t3 pulls along them and G = [[g1, g2, 0], [0, 0, 0]]
  (rank 1, lost direction u = [0, 1]). The path's slope there makes (M q')_2 = 0 (q'' = 0 and
  the velocity terms vanish too), so u . tau = g_2 = m_2 g l_c2 cos(theta_2) != 0 for every
  (a, b): the path needs an elbow torque the tendons cannot produce, infeasible.
gravity:
- 0
- -9.81
- 0
bodies:
- type: chain
  name: arm
  base:
  - 0
  - 0
  - 0
  planar: true
  bars:
  - name: l1
    length: 1.0
    mass: 1.0
  - name: l2
    length: 0.8
    mass: 0.5
anchors:
- name: left
  position:
  - -0.5
  - 0
  - 0
- name: right
  position:
  - 0.5
  - 0
  - 0
tendon_defaults:
  f_y: 100
tendons:
- name: t1
  nodes:
  - left
  - arm.l1.tip
- name: t2
  nodes:
  - right
  - arm.l1.tip
- name: t3
  nodes:
  - arm.base
  - arm.l2.tip
path:
  type: expression
  q:
  - 0.6 + 0.5 * s
  - 0.6 + 0.5 * s + -1.4374999999999998 * (s - 0.5)
