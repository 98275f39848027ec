# Variant: the default PixelLoop agent without goal homing (`home`): near the goal it only
# follows the costmap, which the camera sees no nearer than ~1.2 m (the agent before homing).
# Tuning protocol, detected loops: 31 of 48 episodes, as the default (no outcome differs),
# SPL-A 44.4 as the default.
name: PixelLoop-no-home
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
  # whose goal lies back along the route: 15 of 27 against 10)
  reverse: true
  reference_share: 0.15
  densify_reference: true
  # the live image's matcher (candidates verified sparse, the reference densified)
  live_matcher: {max_features: 1000, densify_max_points: 800}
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
