# Training scene (visual vocabulary); never evaluated.
name: train_0
split: train
seed: 300
description: "Training scene (visual vocabulary); never evaluated."
layout:
  footprint: [13.0, 11.0]
  corridor: straight
  corridor_width: 1.4
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
