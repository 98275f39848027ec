"""Train the detector's visual vocabulary on the validation and train scenes (never the
benchmark scenes) and write it to pixelloop_bench/loops/data/vocabulary.npz.

    .venv/bin/python scripts/train_vocabulary.py [--size 64] [--seed 0] [--out PATH]

Deterministic: the same scenes, route settings and seed give the same words.
"""

from __future__ import annotations

import argparse
import time

from pixelloop_bench.loops.vocabulary import (
    default_vocabulary_path,
    train_default_vocabulary,
    training_scenes,
)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=64, help="number of words")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help=f"default: {default_vocabulary_path()}")
    parser.add_argument("--cache-dir", default=None)
    args = parser.parse_args()
    t0 = time.perf_counter()
    vocab = train_default_vocabulary(args.out, args.cache_dir, args.size, args.seed)
    print(
        f"{vocab.size} words from {vocab.meta['descriptors']} descriptors of "
        f"{', '.join(training_scenes())} in {time.perf_counter() - t0:.0f} s "
        f"(digest {vocab.digest}) -> {args.out or default_vocabulary_path()}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
