# A square plan around an L-shaped corridor.
name: bench_4
split: benchmark
seed: 104
description: "A square plan around an L-shaped corridor."
layout:
  footprint: [13.0, 13.0]
  corridor: L
  corridor_width: 1.4
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
