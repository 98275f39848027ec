# Rooms opening into each other, no corridor.
name: bench_2
split: benchmark
seed: 102
description: "Rooms opening into each other, no corridor."
layout:
  footprint: [12.0, 12.0]
  corridor: none
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
