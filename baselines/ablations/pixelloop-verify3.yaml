# Ablation: the PixelLoop agent as it was before `verify` was tuned to 2, verifying the
# reference and two other window frames per perception, and before ranked relocalization
# (`relocalize`, off here). `pixelloop-bench bench --only agent --agents baselines/pixelloop.yaml
# baselines/ablations/pixelloop-verify3.yaml` times the two side by side.
name: PixelLoop-verify3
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
  reference_share: 0.15
  densify_reference: true
  # the live image's matcher (candidates verified sparse, the reference densified)
  live_matcher: {max_features: 1000, densify_max_points: 800}
  localizer:
    window: 3
    verify: 3
    retrieve: 8
    min_matches: 8
