# Image graph in the manner of GNM-Adapted (paper Table II): map frames as nodes, Dijkstra over
# hops between consecutive frames and loop pairs, a sub-goal image `lookahead` hops ahead on the
# plan. GNM's learnt temporal distance and waypoint prediction are replaced by classical
# equivalents (verified matches; the sub-goal camera's position by planar fits of matched 3D
# points and the map run's visual odometry), so this is not GNM's network: see
# pixelloop_bench/agents/image_graph_agent.py. Same localization, CARE and stuck rule as
# PixelLoop; `eval` sweeps the loop source.
name: Image graph (GNM-Adapted style)
agent: image-graph
loop_source: detected
matcher: classical
depth: noisy
localization: visual
params:
  perceive_every: 2
  lookahead: 2
  live_matcher: {max_features: 1000}
  localizer:
    window: 3
    verify: 2
    retrieve: 8
    min_matches: 8
    relocalize: 8
