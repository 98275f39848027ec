# Image graph in the manner of the public GNM (paper Table II, "GNM"): the image-graph agent of
# baselines/image-graph.yaml without graph planning. The node and each sub-goal go greedily by
# the temporal distance to the goal frame (frames apart in the map run, counted where GNM
# predicts it with a learnt network), over consecutive frames and loop pairs: a loop is taken
# only where it lands nearer the goal in time (pixelloop_bench/topo/image_graph.py,
# greedy_to). Same classical localization, waypoints, CARE and stuck rule as the GNM-Adapted
# style file; `eval` sweeps the loop source.
name: Image graph, no planning (GNM style)
agent: image-graph
loop_source: detected
matcher: classical
depth: noisy
localization: visual
params:
  perceive_every: 2
  lookahead: 2
  planning: false
  live_matcher: {max_features: 1000}
  localizer:
    window: 3
    verify: 2
    retrieve: 8
    min_matches: 8
    relocalize: 8
