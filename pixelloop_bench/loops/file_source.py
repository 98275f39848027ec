"""The `file` loop source: a user's own pairs file (`i j` lines, see `read_pairs_file`),
validated against the run it is used with."""

from __future__ import annotations

from pathlib import Path

from pixelloop_bench.loops.pairs import LoopFileError, LoopPairs, load_loop_pairs
from pixelloop_bench.mapping.maprun import MapRun


class FileLoops:
    """Loops read from a text file; never cached (the user may edit the file)."""

    name = "file"
    cacheable = False

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def describe(self) -> dict:
        return {"name": self.name, "path": str(self.path)}

    def detect(self, run: MapRun) -> LoopPairs:
        try:
            loaded = load_loop_pairs(self.path, n_frames=len(run))
        except LoopFileError as exc:  # name the scene whose run the file does not fit
            raise LoopFileError(f"{exc} (for the mapping run {run.key})") from exc
        params = {**self.describe(), "from_source": loaded.source, "from_params": loaded.params}
        return LoopPairs(loaded.pairs, loaded.scores, self.name, params, run.key)
