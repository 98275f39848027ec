# The geodesic oracle: follows the shortest path with the ground-truth pose. Not a navigation
# method: it checks that every episode is feasible and bounds what any agent can score.
name: Oracle (ground-truth pose + geodesic path)
agent: oracle
privileged: true
loop_source: none
matcher: none
depth: gt
localization: oracle
