"""Loop closures of mapping runs: the interface, the oracle, the detector, their quality.

from pixelloop_bench.loops import get_loop_source, loops_for_run
loops = loops_for_run(get_loop_source("detected"), run)  # LoopPairs, cached
"""

from pixelloop_bench.loops.base import LoopSource, NoLoops
from pixelloop_bench.loops.cache import loops_for_run
from pixelloop_bench.loops.pairs import (
    LoopFileError,
    LoopPairs,
    load_loop_pairs,
    read_pairs_file,
    save_loop_pairs,
)
from pixelloop_bench.loops.registry import (
    get_loop_source,
    loop_source_names,
    register_loop_source,
)
from pixelloop_bench.loops.suppression import select_loops

__all__ = [
    "LoopFileError",
    "LoopPairs",
    "LoopSource",
    "NoLoops",
    "get_loop_source",
    "load_loop_pairs",
    "loop_source_names",
    "loops_for_run",
    "read_pairs_file",
    "register_loop_source",
    "save_loop_pairs",
    "select_loops",
]
