name: q1
description: >
  Pure force interaction (paper Q1): only force compliance is on (Q = Q' = 0, no CBFs). The user
  pushes forward, pulls back, pushes sideways and twists the cane; the robot moves as the force
  accumulates and comes to rest when it is released.
duration: 20.0
start: [0.0, 0.0, 0.0]
goal: null
functions: {fc: true, gn: false, oa: false}
cbf: robot-user-soft
user:
  pushes:
    - {t0: 1.0, t1: 4.0, force: [25.0, 0.0]}
    - {t0: 6.0, t1: 8.0, force: [-20.0, 0.0]}
    - {t0: 10.0, t1: 12.5, force: [0.0, 20.0]}
    - {t0: 14.5, t1: 17.0, twist: 3.0}
randomise:
  - {key: user.pushes.0.force, offset: [[-5.0, 5.0], [-2.0, 2.0]]}
  - {key: user.pushes.2.force, offset: [[-2.0, 2.0], [-5.0, 5.0]]}
