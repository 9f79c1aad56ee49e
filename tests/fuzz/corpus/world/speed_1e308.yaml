format: pipeslam-world/1
name: t
kind: pipes
inner_diameter_m: 0.6
nodes:
  - {id: A, type: opening, at: [0, 0, 0]}
  - {id: B, type: bend, at: [10, 0, 0], radius_m: 1.0}
  - {id: C, type: opening, at: [10, 10, 0]}
pipes:
  - [A, B]
  - [B, C]
routes:
  - {name: r, via: [A, B, C]}
mission: {mover_speed_m_s: 1e308}
