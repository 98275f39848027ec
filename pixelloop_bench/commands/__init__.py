"""The `pixelloop-bench` commands, one module per stage of the data flow.

common      shared arguments and helpers
world       scenes, mapping runs, protocols, the geodesic oracle
maps        loop sources, matcher precision, the costmap-MAE table
navigation  the benchmark sweep (eval), costmap strips, the smoke run
bench       speed benchmarks
"""
