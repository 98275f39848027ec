# Training scene (visual vocabulary); never evaluated.
name: train_1
split: train
seed: 301
description: "Training scene (visual vocabulary); never evaluated."
layout:
  footprint: [14.0, 12.0]
  corridor: L
  corridor_width: 1.4
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
