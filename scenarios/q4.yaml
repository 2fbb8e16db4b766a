name: q4
description: >
  Force-compliant autonomous navigation with a dynamic obstacle (paper Q4, Table IV): the robot
  guides the user along a straight route; a pedestrian at 1.5 m/s walks straight at the point
  where the user will be, ignoring them; after the encounter the user pulls the robot to slow
  down.
duration: 60.0
start: [0.0, 0.0, 0.0]
goal: [14.0, 0.0]
goal_tolerance: 0.4
map: {origin: [-3.0, -6.0], size: [20.0, 12.0], resolution: 0.1}
functions: {fc: true, gn: true, oa: true}
agents:
  - {kind: pedestrian, start: [6.0, -6.0], toward: [4.3, 0.0], speed: 1.5, radius: 0.25,
     height: 1.75, start_time: 11.5}
user:
  pushes:
    - {t0: 22.0, t1: 25.0, force: [-15.0, 0.0]}
randomise:
  - {key: agents.0.start, choice: [[6.0, -6.0], [6.5, 6.0]]}
  - {key: agents.0.start, offset: [[-1.0, 1.0], [-0.3, 0.3]]}
  - {key: agents.0.toward, offset: [[-0.5, 0.5], [-0.2, 0.2]]}
  - {key: agents.0.start_time, offset: [-1.5, 1.5]}
config:
  mpc: {d_safe_robot: 0.5, d_safe_user: 0.5}
