"""Pixel-level topological maps of mapping runs (the core of PixelLoop).

graph      observations, contraction of matched pixels into nodes, per-frame EMST edges
emst       exact Euclidean minimum spanning trees (Delaunay + MST, Prim fallback)
store      cache keys, npz save/load, `ensure_graph`
plan       goals, Dijkstra, `GoalPlan` (node distances + costmaps), `query_costmap`
costmap    the exact costmap fill: inputs grouped by frame, goal site, observation pixels
cone_fill  its compiled kernel (dominance pruning, tile bounds, per-pixel minimum)
reference  geodesic and GT-correspondence reference costmaps
pictures   costmap overlays for one goal
"""
