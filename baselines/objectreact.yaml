# Object graph in the manner of ObjectReact (paper Table II, "ObjectReact"): the PixelLoop
# agent of baselines/pixelloop.yaml with an object-level map in place of the pixel-level one.
# Nodes are image regions of the map frames (Felzenszwalb segmentation of colour and sensor
# depth: a classical stand-in for ObjectReact's SAM segments), joined within a frame along
# the Delaunay triangulation of their centroids (3D distances) and across frames where the
# pixel map's matches make two regions each other's best partner (zero cost; loop pairs
# included). Map and live costmaps paint each region with one path length (the WayObject
# costmap); ObjectReact's learnt controller is replaced by the same analytic waypoint
# controller, CARE and stuck rule as PixelLoop (pixelloop_bench/agents/object_graph_agent.py).
# `eval` sweeps the loop source.
name: Object graph (ObjectReact style)
agent: object-graph
loop_source: detected
matcher: classical
depth: noisy
localization: visual
params:
  # the object map: regions and the matches that make two of them one object
  segmenter: {scale: 800, sigma: 0.5, min_size: 120, depth_weight: 60, max_share: 0.08}
  min_shared: 3
  # the rest as baselines/pixelloop.yaml
  perceive_every: 2
  retrace: true
  reverse: true
  home: true
  reference_share: 0.15
  densify_reference: true
  live_matcher: {max_features: 700, densify_max_points: 800}
  localizer:
    window: 3
    verify: 2
    retrieve: 8
    min_matches: 8
    relocalize: 8
