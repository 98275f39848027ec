"""Which episode errors are results and which are not.

An agent's own failure (its code raised while driving) is deterministic: it is recorded, and
the table counts the episode as failed. An infrastructure failure (a file that cannot be
read or decoded, a damaged cache, a killed worker, memory) says nothing about the agent: it
is never recorded as a result; the sweep retries the episode and, if it fails again, reports
it, and the command exits non-zero.
"""

from __future__ import annotations

import json
import pickle
import traceback
import zipfile
import zlib
from concurrent.futures.process import BrokenProcessPool

AGENT = "agent"
INFRASTRUCTURE = "infrastructure"
# what reading the cache or the machine raises, never a verdict on the agent
INFRASTRUCTURE_TYPES: tuple[type[BaseException], ...] = (
    OSError,
    EOFError,
    MemoryError,
    zipfile.BadZipFile,
    zlib.error,
    pickle.UnpicklingError,
    json.JSONDecodeError,
    BrokenProcessPool,
)


class InfrastructureError(RuntimeError):
    """An episode could not be run for a reason outside the agent (picklable, so that it
    crosses from a worker process)."""

    def __init__(self, episode: str, message: str) -> None:
        super().__init__(f"{episode}: {message}")
        self.episode, self.message = episode, message

    def __reduce__(self):
        return (InfrastructureError, (self.episode, self.message))


def error_kind(exc: BaseException) -> str:
    """`infrastructure` for I/O, decoding, memory and worker failures, else `agent`."""
    return INFRASTRUCTURE if isinstance(exc, INFRASTRUCTURE_TYPES) else AGENT


def first_line(exc: BaseException) -> str:
    """The exception as one line: its type and message."""
    text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    return text.splitlines()[0] if text else type(exc).__name__


class SweepIncomplete(RuntimeError):
    """Episodes that still failed for infrastructure reasons after their retries."""

    def __init__(self, failures: dict[str, str]) -> None:
        self.failures = dict(failures)
        first = next(iter(self.failures.items()))
        super().__init__(
            f"{len(self.failures)} episode(s) could not be run (not recorded; rerun to retry "
            f"them), first {first[0]}: {first[1]}"
        )


def error_summary(records: list[dict], failures: dict[str, str]) -> list[str]:
    """Lines for the end of a run: errored episodes per kind with the first error of each."""
    lines = []
    agent = [r for r in records if r.get("error")]
    if agent:
        first = agent[0]["error"].splitlines()[0]
        lines.append(
            f"{len(agent)} episode(s) ended with an agent error (recorded as failures), "
            f"first {agent[0]['episode']} [{agent[0]['loop_source']}]: {first}"
        )
    if failures:
        eid, message = next(iter(failures.items()))
        lines.append(
            f"{len(failures)} episode(s) failed for infrastructure reasons (not recorded; "
            f"rerun to retry them), first {eid}: {message}"
        )
    return lines
