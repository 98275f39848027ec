# A tiny CI scene: a short corridor with rooms on both sides, one room-to-room door.
name: tiny_corridor
split: smoke
seed: 11
description: "A short corridor with three rooms (CI)."
layout:
  footprint: [5.6, 5.2]
  corridor: straight
  corridor_width: 1.2
  min_room: 2.4
  max_room: 2.9
  min_cycles: 1
  door_width: [0.9, 1.0]
furniture:
  per_room: [0, 1]
  min_total: 2
