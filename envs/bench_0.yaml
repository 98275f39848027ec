# Two rows of rooms along a straight corridor.
name: bench_0
split: benchmark
seed: 100
description: "Two rows of rooms along a straight corridor."
layout:
  footprint: [14.0, 11.0]
  corridor: straight
  corridor_width: 1.4
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
