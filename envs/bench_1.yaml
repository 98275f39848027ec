# Rooms around an L-shaped corridor.
name: bench_1
split: benchmark
seed: 101
description: "Rooms around an L-shaped corridor."
layout:
  footprint: [16.0, 10.0]
  corridor: L
  corridor_width: 1.4
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
