# Validation scene for tuning thresholds; never used for reported numbers.
name: val_0
split: validation
seed: 200
description: "Validation scene for tuning thresholds; never used for reported numbers."
layout:
  footprint: [14.0, 12.0]
  corridor: straight
  corridor_width: 1.4
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
