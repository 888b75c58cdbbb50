name: robot6_vel_acc
description: >
  A toppra-style standard problem: 6 DOF, joint-space cubic spline (scipy CubicSpline,
  not-a-knot) through 5 waypoints at s = 0, 0.25, 0.5, 0.75, 1, with |qdot_i| <= 2 rad/s and
  |qddot_i| <= 3 rad/s^2, rest to rest. No tendons and no torque limits, so the plant's
  dynamics do not enter: the six planar bars only supply six generalized coordinates.
  Benchmark reference: toppra.SplineInterpolator + JointVelocityConstraint +
  JointAccelerationConstraint (benchmarks/run.py).
gravity: [0, 0, 0]
bodies:
  - type: chain
    name: arm
    base: [0, 0, 0]
    planar: true
    bars:
      - {name: b1, length: 0.3, mass: 1.0}
      - {name: b2, length: 0.3, mass: 1.0}
      - {name: b3, length: 0.3, mass: 1.0}
      - {name: b4, length: 0.3, mass: 1.0}
      - {name: b5, length: 0.3, mass: 1.0}
      - {name: b6, length: 0.3, mass: 1.0}
path:
  type: waypoints
  s: [0.0, 0.25, 0.5, 0.75, 1.0]
  bc: not-a-knot
  q:
    - [0.0011085547122109732, -0.2895440692501988, -1.1160663030644142, -0.012882756745794295, -0.3783614642079181, -0.4811353628769039]
    - [-1.517331178795672, -0.49087198122174647, -0.24068057850267277, -0.6479474602216037, 0.6358910802468317, 1.7401173052851766]
    - [0.2966822177114033, 0.7075036618518883, 1.8228157631182367, 0.4307690294988926, 1.542729625488087, -0.9007211714166887]
    - [-0.13712501037800534, 1.29757901208005, 0.6752711674321854, 0.03195811696669851, 0.9181458962974814, 0.3805094664402412]
    - [0.5163674872379074, -0.35523945834610365, 0.2087770012272209, 0.32841107596844443, -0.4982247664794937, -2.0917767735404675]
limits:
  qdot: 2.0
  qddot: 3.0
sdot_start: 0.0
sdot_end: 0.0
