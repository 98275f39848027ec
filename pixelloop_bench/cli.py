"""The `pixelloop-bench` command line: global options, then one sub-command per task (see
`pixelloop_bench.commands`)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from pixelloop_bench.commands import bench, maps, navigation, world
from pixelloop_bench.config import ConfigError
from pixelloop_bench.eval.errors import SweepIncomplete
from pixelloop_bench.mapping.route import RouteError

# what a user's input or scene can cause: one line naming the cause, no traceback
EXPECTED_ERRORS = (ConfigError, ValueError, FileNotFoundError, RouteError, SweepIncomplete)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pixelloop-bench", description=__doc__)
    parser.add_argument(
        "--cache-dir",
        default=None,
        help="cache folder (default: $PIXELLOOP_BENCH_CACHE or ~/.cache)",
    )
    parser.add_argument(
        "--traceback", action="store_true", help="show the full traceback of an error"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for module in (world, maps, navigation, bench):
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except EXPECTED_ERRORS as exc:
        if args.traceback:
            raise
        print(f"pixelloop-bench: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
