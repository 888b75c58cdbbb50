name: plant1_anchors
description: >
  Plant 1 (Sec. 8, Fig. 5): where should the second arm's base, the anchor of tendons t1 and t2,
  be? Its position (x, y) over an 11 x 11 grid around the shipped (2, 0), the joint-space path
  and the tendon network unchanged, least-squares allocation (Corollary 2). Where the
  prestress cannot hold the path at rest the candidate is infeasible and kept as such.
solver: reachability
grid: 1000
xlabel: "x of arm2.base [m]"
sweeps:
  - name: base_xy
    spec: ../plant1.yaml
    params: ["bodies.1.base.0=1.7:2.3:11", "bodies.1.base.1=-0.3:0.3:11"]
