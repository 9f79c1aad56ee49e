format: pipeslam-world/1
name: r
kind: room
room: {size_m: [1e308, 9, 3]}
routes:
  - {name: l, waypoints: [[1, 1], [5, 1]]}
