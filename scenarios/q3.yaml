name: q3
description: >
  Force interaction with obstacle avoidance (paper Q3, Table III): the user directs the walk by
  pushing straight ahead, with no global route; two rows of obstacles lie across the push, the
  first with an obstacle on the push line and the second staggered against it, so the robot
  must lead the user sideways through the gaps
  while staying as close to the pushed direction as it can. The user, trailing on the cane,
  cuts the corners round the gaps' edges.
duration: 40.0
start: [0.0, 0.0, 0.0]
goal: [12.0, 0.0]
goal_tolerance: 3.0
functions: {fc: true, gn: false, oa: true}
user:
  intents:
    - {heading: 0.0, speed: 0.45, t0: 0.5, gain: 60.0, max_force: 30.0}
statics:
  # first row at x = 4: a box on the push line, posts 2.3 m to either side of it
  - box: {center: [4.0, -0.1], size: [0.5, 0.6], yaw: 0.0, height: 0.9}
  - cylinder: {center: [4.0, 2.2], radius: 0.2, height: 1.0}
  - cylinder: {center: [4.0, -2.4], radius: 0.2, height: 1.0}
  # second row at x = 8, staggered: the gaps of the first row are blocked
  - box: {center: [8.0, 1.2], size: [0.5, 0.6], yaw: 0.0, height: 0.9}
  - box: {center: [8.0, -1.2], size: [0.5, 0.6], yaw: 0.0, height: 0.9}
  # walls keep the walk in a 7 m wide hall
  - wall: {from: [-2.0, -3.6], to: [15.0, -3.6], thickness: 0.2, height: 2.0}
  - wall: {from: [-2.0, 3.6], to: [15.0, 3.6], thickness: 0.2, height: 2.0}
randomise:
  - {key: statics.0.box.center, offset: [[-0.4, 0.4], [-0.3, 0.3]]}
  - {key: statics.1.cylinder.center, offset: [[-0.3, 0.3], [-0.2, 0.2]]}
  - {key: statics.2.cylinder.center, offset: [[-0.3, 0.3], [-0.2, 0.2]]}
  - {key: statics.3.box.center, offset: [[-0.4, 0.4], [-0.3, 0.3]]}
  - {key: statics.4.box.center, offset: [[-0.4, 0.4], [-0.3, 0.3]]}
  - {key: user.intents.0.heading, offset: [-0.08, 0.08]}
  - {key: user.intents.0.speed, offset: [-0.05, 0.1]}
config:
  mpc: {d_safe_robot: 0.45, d_safe_user: 0.45}
