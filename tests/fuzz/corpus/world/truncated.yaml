format: pipeslam-world/1
name: t
kind: pipes
inner_diameter_m: 0.6
nodes:
  - {id: A, type: opening, at: [0, 0, 0]}
  - 