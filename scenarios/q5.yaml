name: q5
description: >
  Long-distance guiding indoors and out (paper Q5): a route of 220 m from a building's
  corridor, through a glass door, along a plaza, a path and a park, with static obstacles
  (planters, a door frame, posts, benches, a curb along the path, a low planter edge, lamp
  posts, trees, a parked cart) and moving ones: electric bikes at 2 m/s, a person pushing a cart
  at 1.5 m/s, runners at 3 m/s, a stroller at 0.8 m/s and walkers.
duration: 800.0
start: [0.0, 0.0, 0.0]
goal: [35.0, 105.0]
goal_tolerance: 0.6
route: [[0.0, 0.0], [30.0, 0.0], [30.0, 25.0], [75.0, 25.0], [75.0, 62.0], [35.0, 62.0], [35.0, 105.0]]
statics:
  # the corridor (indoors): walls 2.4 m apart, a glass door frame at its end
  - wall: {from: [-2.0, -1.2], to: [28.6, -1.2], thickness: 0.2, height: 2.5}
  - wall: {from: [-2.0, 1.2], to: [28.6, 1.2], thickness: 0.2, height: 2.5}
  - box: {center: [12.0, -0.85], size: [0.6, 0.5], yaw: 0.0, height: 1.0}
  - cylinder: {center: [20.0, 0.75], radius: 0.25, height: 0.8}
  - box: {center: [28.6, -0.95], size: [0.2, 0.3], yaw: 0.0, height: 2.5}
  - box: {center: [28.6, 0.95], size: [0.2, 0.3], yaw: 0.0, height: 2.5}
  # the plaza (outdoors): a flower planter, posts and a bench
  - cylinder: {center: [30.8, 12.0], radius: 0.5, height: 0.7}
  - cylinder: {center: [29.0, 18.0], radius: 0.12, height: 1.2}
  - box: {center: [45.0, 26.3], size: [1.8, 0.5], yaw: 0.0, height: 0.5}
  - polygon: {points: [[55.0, 26.0], [58.0, 26.0], [58.0, 26.7], [56.0, 26.7], [56.0, 28.7], [55.0, 28.7]], height: 0.8}
  # the path: a curb along its right side
  - curb: {from: [76.3, 27.0], to: [76.3, 60.0], width: 0.3, height: 0.2}
  - cylinder: {center: [74.0, 40.0], radius: 0.15, height: 1.0}
  # the park, westwards: a bench and a lamp post beside the path, a low planter edge along it
  - box: {center: [62.0, 63.25], size: [1.8, 0.5], yaw: 0.0, height: 0.45}
  - cylinder: {center: [55.0, 61.3], radius: 0.12, height: 3.5}
  - curb: {from: [50.0, 61.0], to: [40.0, 61.0], width: 0.3, height: 0.15}
  # and northwards: trees either side and a parked cart
  - cylinder: {center: [36.0, 75.0], radius: 0.3, height: 4.0}
  - cylinder: {center: [34.2, 88.0], radius: 0.2, height: 4.0}
  - box: {center: [35.8, 97.0], size: [0.6, 0.8], yaw: 0.2, height: 1.0}
agents:
  - {kind: bike, start: [40.0, 29.0], waypoints: [[40.0, 20.0]], speed: 2.0, radius: 0.45, height: 1.2, start_time: 80.0}
  - {kind: bike, start: [65.0, 21.0], waypoints: [[65.0, 30.0]], speed: 2.0, radius: 0.45, height: 1.2, start_time: 100.0}
  - {kind: cart, start: [31.5, 30.0], waypoints: [[31.5, 5.0]], speed: 1.5, radius: 0.4, height: 1.1, start_time: 45.0}
  - {kind: runner, start: [72.5, 65.0], waypoints: [[72.5, 22.0]], speed: 3.0, radius: 0.25, height: 1.8, start_time: 130.0}
  - {kind: stroller, start: [50.0, 23.5], waypoints: [[70.0, 23.5]], speed: 0.8, radius: 0.35, height: 1.1, start_time: 60.0}
  - {kind: pedestrian, start: [10.0, 0.3], waypoints: [[-2.0, 0.3]], speed: 1.0, radius: 0.25, height: 1.7, start_time: 5.0, reactive: true}
  - {kind: bike, start: [52.0, 70.0], waypoints: [[52.0, 54.0]], speed: 2.0, radius: 0.45, height: 1.2, start_time: 357.0}
  - {kind: pedestrian, start: [33.6, 110.0], waypoints: [[33.6, 60.0]], speed: 1.2, radius: 0.25, height: 1.7, start_time: 445.0, reactive: true}
  - {kind: runner, start: [25.0, 82.0], waypoints: [[45.0, 82.0]], speed: 3.0, radius: 0.25, height: 1.8, start_time: 439.5}
config:
  mpc: {d_safe_robot: 0.45, d_safe_user: 0.45}
  route: {speed: 0.55}
randomise:
  - {key: agents.0.start_time, offset: [-15.0, 15.0]}
  - {key: agents.1.start_time, offset: [-15.0, 15.0]}
  - {key: agents.2.start_time, offset: [-10.0, 10.0]}
  - {key: agents.3.start_time, offset: [-20.0, 20.0]}
  - {key: agents.4.start_time, offset: [-10.0, 10.0]}
  - {key: agents.5.start, offset: [[-2.0, 2.0], [-0.2, 0.2]]}
  - {key: agents.6.start_time, offset: [-3.0, 3.0]}
  - {key: agents.7.start_time, offset: [-15.0, 15.0]}
  - {key: agents.8.start_time, offset: [-3.0, 3.0]}
