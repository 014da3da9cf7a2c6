reference:
  waypoints_m: [[0.3, 1.2], [3, 0], [0.3, 1.2]]
