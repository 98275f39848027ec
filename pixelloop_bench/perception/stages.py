"""Two-stage matching for agents that match one live image against several map frames:
`features(view)` once per view, then `match_features(fa, fb, a, b)` per pair. Matchers that
have only the documented `match(a, b)` (the `gt` backend, a user's learned matcher) are seen
through `Pairwise`, whose features are the views themselves."""

from __future__ import annotations

from pixelloop_bench.perception.types import Matcher, Matches, View, uses_ground_truth


class Pairwise:
    """A `match(a, b)`-only matcher with the two-stage interface."""

    def __init__(self, matcher: Matcher) -> None:
        self.matcher = matcher
        self.name = matcher.name
        self.uses_ground_truth = uses_ground_truth(matcher)

    def features(self, view: View) -> View:
        return view

    def match_features(self, fa: View, fb: View, a: View, b: View) -> Matches:
        return self.matcher.match(a, b)

    def __repr__(self) -> str:
        return f"Pairwise({self.matcher!r})"


def two_stage(matcher: Matcher):
    """The matcher itself when it has `features` and `match_features`, else `Pairwise`."""
    if hasattr(matcher, "features") and hasattr(matcher, "match_features"):
        return matcher
    return Pairwise(matcher)
