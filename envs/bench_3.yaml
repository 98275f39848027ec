# A north-south corridor between two wings.
name: bench_3
split: benchmark
seed: 103
description: "A north-south corridor between two wings."
layout:
  footprint: [12.0, 15.0]
  corridor: straight
  corridor_width: 1.4
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
