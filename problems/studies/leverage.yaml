name: leverage
description: >
  The leverage claim of Sec. 4 as a curve. The same link (a = sqrt(3)/2, m = 1 kg), the same
  90-degree rotation from rest to rest, the same tendon yields (f_y = 100 N, two tendons):
  system 1 (fig2_system1) turns it with a pulley of radius r, system 2 (fig2_system2) pulls its
  tip from two anchors at distance b on either side of the pivot. Minimum time against the
  ratio r/a (system 1) and e = b/a (system 2), e from 0.05 to 2. The paper's designs
  (r = 1/10, r/a = 0.115; b = 1/2, e = 0.577) are marked. System 1's oracle is
  T = 2 sqrt(J dtheta / (r f_y)), J = m a^2 / 3.
solver: reachability
grid: 1000
xlabel: "r / a (system 1, pulley)   and   e = b / a (system 2, tensegrity)"
sweeps:
  - name: system2
    spec: ../fig2_system2.yaml
    # b = e a for e = 0.05 ... 2 in 40 steps; both anchors move (right at +b, left at -b)
    params: ["anchors.1.position.0,-anchors.0.position.0=0.04330127018922193:1.7320508075688772:40"]
    x_scale: 0.8660254037844386
    label: "system 2 (anchors at +-b): e = b/a"
  - name: system1
    spec: ../fig2_system1.yaml
    # r = (r/a) a for r/a = 0.05 ... 2 in 40 steps; the tendons wind in opposite senses
    params: ["tendons.0.pulleys.0.radius,-tendons.1.pulleys.0.radius=0.04330127018922193:1.7320508075688772:40"]
    x_scale: 0.8660254037844386
    label: "system 1 (pulley of radius r): r/a"
