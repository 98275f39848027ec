"""PixelLoop-Bench: topological visual navigation with loop closures, on a CPU.

Importing the package registers the Gymnasium environment ``PixelLoopNav-v0``.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

ENV_ID = "PixelLoopNav-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="pixelloop_bench.sim.env:PixelLoopNavEnv")
