# Training scene (visual vocabulary); never evaluated.
name: train_2
split: train
seed: 302
description: "Training scene (visual vocabulary); never evaluated."
layout:
  footprint: [12.0, 11.0]
  corridor: none
  min_room: 2.6
  max_room: 5.0
  min_cycles: 2
furniture:
  per_room: [1, 3]
  min_total: 15
