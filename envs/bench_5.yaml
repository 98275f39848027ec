# A long, narrow plan along one corridor.
name: bench_5
split: benchmark
seed: 105
description: "A long, narrow plan along one corridor."
layout:
  footprint: [17.0, 9.0]
  corridor: straight
  corridor_width: 1.4
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
