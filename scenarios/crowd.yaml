name: crowd
description: >
  A crowd crossing the way (beyond the paper): the robot guides the user 16 m along an open
  walkway while 6 to 12 people at 0.5 to 1.5 m/s cross it in both directions; about half of
  them react to the robot, the user and each other (social force), the others walk straight
  on regardless.
duration: 80.0
start: [0.0, 0.0, 0.0]
goal: [16.0, 0.0]
goal_tolerance: 0.5
map: {origin: [-3.0, -8.0], size: [22.0, 16.0], resolution: 0.1}
config:
  mpc: {d_safe_robot: 0.45, d_safe_user: 0.45}
randomise:
  - crowd: {count: [6, 12], region: [2.0, -7.0, 15.0, 7.0], speed: [0.5, 1.5], reactive: 0.5, start_time: [0.0, 25.0], radius: 0.25}
