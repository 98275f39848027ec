# The PixelLoop controller (waypoints, CARE, stuck rule) fed the perfect geodesic costmap of
# the live view. Not a navigation method: it bounds what the controller can do.
name: Controller with GT costmap
agent: costmap-oracle
privileged: true
loop_source: none
matcher: none
depth: gt
localization: oracle
