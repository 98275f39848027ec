"""The visual vocabulary of the place descriptor: k-means words of dense RootSIFT.

Learned only on frames of the validation and train scenes (never a benchmark scene) by
`train_vocabulary`, which is deterministic (fixed frame subsampling and k-means seed), and
shipped as `pixelloop_bench/loops/data/vocabulary.npz` (see scripts/train_vocabulary.py).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.cluster.vq import kmeans2

from pixelloop_bench.loops.features import DenseParams, DenseSift, to_gray
from pixelloop_bench.mapping.maprun import MapRun

VOCABULARY_FILE = "vocabulary.npz"
TRAIN_SPLITS = ("validation", "train")


@dataclass(frozen=True)
class Vocabulary:
    words: np.ndarray  # (K, 128) float32 cluster centres in RootSIFT space
    dense: DenseParams
    meta: dict  # scenes, frames, seed: how it was trained

    @property
    def size(self) -> int:
        return len(self.words)

    @property
    def digest(self) -> str:
        """Short content hash, part of the detector's cache key."""
        h = hashlib.sha256(np.ascontiguousarray(self.words, np.float32).tobytes())
        h.update(json.dumps(asdict(self.dense), sort_keys=True).encode())
        return h.hexdigest()[:10]

    def save(self, path: str | Path) -> None:
        import io

        from pixelloop_bench.io import atomic_write_bytes

        buf = io.BytesIO()
        np.savez_compressed(
            buf,
            words=self.words.astype(np.float32),
            dense=json.dumps(asdict(self.dense)),
            meta=json.dumps(self.meta, sort_keys=True),
        )
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> Vocabulary:
        with np.load(path) as z:
            return cls(
                z["words"].astype(np.float32),
                DenseParams(**json.loads(str(z["dense"]))),
                json.loads(str(z["meta"])),
            )


def default_vocabulary_path() -> Path:
    return Path(str(resources.files("pixelloop_bench.loops") / "data" / VOCABULARY_FILE))


def load_vocabulary(path: str | Path | None = None) -> Vocabulary:
    """The shipped vocabulary (or one at `path`), with a clear error if it is missing."""
    path = Path(path) if path is not None else default_vocabulary_path()
    if not path.exists():
        raise FileNotFoundError(
            f"no visual vocabulary at {path}; train it with "
            "`python scripts/train_vocabulary.py` (uses the validation and train scenes)"
        )
    return Vocabulary.load(path)


def check_training_scene(split: str, name: str) -> None:
    if split not in TRAIN_SPLITS:
        raise ValueError(
            f"the vocabulary may only be learned on {' or '.join(TRAIN_SPLITS)} scenes; "
            f"{name} is a {split} scene"
        )


def train_vocabulary(
    runs: list[tuple[str, MapRun]],
    size: int = 64,
    frame_stride: int = 2,
    max_descriptors: int = 60000,
    seed: int = 0,
    dense: DenseParams | None = None,
) -> Vocabulary:
    """k-means (k-means++ init, fixed seed) on dense RootSIFT of every `frame_stride`-th
    frame of the given (split, run) pairs; refuses any run that is not validation or train."""
    dense = dense or DenseParams()
    extractor = DenseSift(dense)
    chunks, used = [], []
    for split, run in runs:
        check_training_scene(split, run.scene_name)
        for i in range(0, len(run), frame_stride):
            chunks.append(extractor(to_gray(run.rgb(i))))
        used.append({"run": run.key, "frames": len(range(0, len(run), frame_stride))})
    data = np.concatenate(chunks).astype(np.float64)
    rng = np.random.default_rng(seed)
    if len(data) > max_descriptors:
        data = data[np.sort(rng.choice(len(data), max_descriptors, replace=False))]
    words, _ = kmeans2(data, size, iter=30, minit="++", seed=np.random.default_rng(seed + 1))
    meta = {
        "runs": used,
        "descriptors": int(len(data)),
        "size": size,
        "frame_stride": frame_stride,
        "seed": seed,
    }
    return Vocabulary(words.astype(np.float32), dense, meta)


def training_scenes() -> list[str]:
    """The validation and train scenes: the only ones the vocabulary may see."""
    from pixelloop_bench.scenes.scene import list_scenes

    return [name for split in TRAIN_SPLITS for name in list_scenes(split)]


def train_default_vocabulary(
    out: str | Path | None = None,
    cache_dir: str | Path | None = None,
    size: int = 64,
    seed: int = 0,
) -> Vocabulary:
    """Train the shipped vocabulary on the mapping runs (160x120) of the validation and train
    scenes and write it to `out` (default: the package's data file)."""
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.scenes.scene import load_scene
    from pixelloop_bench.sim.camera import SensorSettings

    runs = []
    for name in training_scenes():
        scene = load_scene(name, cache_dir)
        runs.append(
            (scene.split, load_map_run(scene, SensorSettings(160, 120), cache_dir=cache_dir))
        )
    vocab = train_vocabulary(runs, size=size, seed=seed)
    vocab.save(out if out is not None else default_vocabulary_path())
    return vocab
