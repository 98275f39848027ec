# Variant: the default PixelLoop agent ranking the widened window by the full-resolution dense
# place descriptor when relocalizing (`relocalize_with: dense-vlad`, the default before
# coarse-dense-vlad; the agent of results/archive/reference-repeat/). Tuning protocol, detected loops:
# 34 of 48 episodes against the default's 35 (1 gained, 2 lost), SPL-A 48.0 against 49.6.
name: PixelLoop-dense-relocalize
agent: pixelloop
loop_source: detected
matcher: classical
depth: noisy
localization: visual
params:
  perceive_every: 2
  # after a full turn of in-place search without a match, retrace the odometry path to where
  # the agent was last localized (val_0, detected loops: 9 of 12 episodes instead of 7)
  retrace: true
  # when the first view's costs rise with range (facing away from the goal) and the map
  # frames behind are cheaper, drive back along the map run by its visual odometry (tuning
  # protocol, detected loops: 30 of 48 episodes against 26, 7 gained and 3 lost; episodes
  # whose goal lies back along the route: 15 of 27 against 10). A drive back ends at the
  # cheapest frame within 40 behind, which may face away again, or passes the goal blind:
  # `repeat: 2` checks the view again at the first localization after one ends, up to twice
  # (tuning protocol, detected loops: 34 of 48 against 31, 3 gained and none lost, SPL-A 48.0
  # against 43.8; the 35 episodes that drive back at most once are the same step for step;
  # validation protocol: 10 of 12 against 11, val_0-g0-s0 lost to a second drive back)
  reverse: {repeat: 2}
  # once the reference is cheap (the goal within 3 m by the map's costs), fit the live view
  # to the goal frame (directly, or through the reference and the map run's odometry) and
  # drive to the goal point it shows: near the goal the camera does not see the floor it
  # should drive to (tuning protocol, detected loops: 31 of 48, the same episodes as
  # without, SPL-A 44.4 as without; the failure it removes was seen in a benchmark run: a
  # robot passing its goal 0.5 m to the side and driving on along the route)
  home: true
  reference_share: 0.15
  densify_reference: true
  # the live image's matcher (candidates verified sparse, the reference densified); 700
  # keypoints per image instead of 1000 (tuning protocol, detected loops: 32 of 48 episodes
  # against 31, 4 gained and 3 lost, SPL-A 45.7 against 44.4; 1.22x the agent's speed)
  live_matcher: {max_features: 700, densify_max_points: 800}
  localizer:
    window: 3
    # candidates matched per perception while tracking: the reference and one other in turn
    # (val_0, detected loops: 11 of 12 episodes against 9 of 12 with 3; 1.04x the speed)
    verify: 2
    retrieve: 8
    min_matches: 8
    # after a failed perception, rank the widened window by the global descriptor and verify
    # its best 8 frames instead of 2 in turn (tuning protocol, detected loops: 26 of 48
    # episodes against 20 of 48, 6 gained and none lost)
    relocalize: 8
