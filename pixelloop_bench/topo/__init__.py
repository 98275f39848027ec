"""Pixel-level topological maps of mapping runs (the core of PixelLoop).

graph      observations, contraction of matched pixels into nodes, per-frame EMST edges
emst       exact Euclidean minimum spanning trees (Delaunay + MST, Prim fallback)
store      cache keys, npz save/load, `ensure_graph`
plan       goals, Dijkstra, `GoalPlan` (node distances + costmaps), `query_costmap`
costmap    the exact costmap fill (dominance pruning, seeds and violators)
envelope   the lower envelope of cones over image tiles (bounds, quarter-tile refinement)
reference  geodesic and GT-correspondence reference costmaps
pictures   costmap overlays for one goal
"""
