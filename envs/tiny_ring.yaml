# A tiny CI scene: four small rooms in a ring, so routes can make a detour.
name: tiny_ring
split: smoke
seed: 7
description: "Four small rooms joined in a ring (CI)."
layout:
  footprint: [5.2, 5.2]
  corridor: none
  min_room: 2.4
  max_room: 2.7
  min_cycles: 1
  door_width: [0.9, 1.0]
furniture:
  per_room: [0, 1]
  min_total: 2
