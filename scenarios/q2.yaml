name: q2
description: >
  Force-compliant autonomous navigation (paper Q2): the robot follows a straight global route;
  the user pushes to speed it up, pulls to slow it down, then pushes sideways to step off the
  route. No obstacle avoidance.
duration: 40.0
start: [0.0, 0.0, 0.0]
goal: [14.0, 0.0]
goal_tolerance: 0.4
map: {origin: [-3.0, -5.0], size: [20.0, 10.0], resolution: 0.1}
functions: {fc: true, gn: true, oa: false}
user:
  pushes:
    - {t0: 4.0, t1: 8.0, force: [20.0, 0.0]}
    - {t0: 12.0, t1: 15.0, force: [-20.0, 0.0]}
    - {t0: 19.0, t1: 22.0, force: [0.0, 18.0]}
randomise:
  - {key: user.pushes.0.t0, offset: [-1.0, 1.0]}
  - {key: user.pushes.2.force, offset: [[-3.0, 3.0], [-4.0, 4.0]]}
