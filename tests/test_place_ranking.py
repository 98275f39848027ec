"""The place descriptors that rank map frames for the localizer (`agents/place_ranking`)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from map_frames import ImageRun, textured

from pixelloop_bench.agents.localization import (
    LocalizerConfig,
    VisualLocalizer,
    place_descriptor_names,
)
from pixelloop_bench.agents.place_ranking import COARSE_WIDTH, PLACE_DESCRIPTORS, DenseVlad
from pixelloop_bench.agents.registry import make_agent


def test_localizer_config_rejects_an_unknown_place_descriptor():
    with pytest.raises(ValueError, match="relocalize_with must be one of"):
        LocalizerConfig(relocalize_with="netvlad")


def test_coarse_dense_vlad_keeps_its_own_cache_and_still_tells_places_apart(tmp_path):
    rgbs = [textured(s) for s in range(3)]
    cache = tmp_path / "run-vlad.npy"
    full = DenseVlad(rgbs, cache)
    coarse = DenseVlad(rgbs, cache, width=COARSE_WIDTH)
    files = [p for p in tmp_path.iterdir() if not p.name.startswith(".")]  # not the seals
    assert len(files) == 2  # one file each: neither loads the other's
    assert not np.allclose(full.map, coarse.map)
    np.testing.assert_array_equal(DenseVlad([], cache, width=COARSE_WIDTH).map, coarse.map)
    shifted = np.roll(rgbs[1], 2, axis=1)  # the same place, the camera turned a little
    sim = coarse.similarity(shifted, np.arange(3))
    assert int(np.argmax(sim)) == 1 and sim[1] > sim[[0, 2]].max() + 0.2


def test_the_localizer_builds_each_named_descriptor_once_per_map(tmp_path):
    rgbs = [textured(s) for s in range(3)]
    navmap = SimpleNamespace(run=ImageRun(rgbs), shared={}, cache_dir=tmp_path)
    loc = VisualLocalizer(navmap, object(), LocalizerConfig())
    coarse = loc.place_descriptor("coarse-dense-vlad")
    assert coarse.width == COARSE_WIDTH and loc.place_descriptor("coarse-dense-vlad") is coarse
    assert loc.place_descriptor("dense-vlad").width is None
    names = sorted(p.name for p in (tmp_path / "localization").iterdir() if p.name[0] != ".")
    assert len(names) == 2 and "-w80-" in names[1] and "-w80-" not in names[0]


def test_the_descriptors_a_localizer_ranks_by():
    assert place_descriptor_names(LocalizerConfig()) == ("dense-vlad",)  # no relocalize
    config = LocalizerConfig(relocalize=8, relocalize_with="coarse-dense-vlad")
    assert place_descriptor_names(config) == ("dense-vlad", "coarse-dense-vlad")
    assert place_descriptor_names(LocalizerConfig(relocalize=8)) == ("dense-vlad",)


class _Unreadable(ImageRun):
    """A map run whose images must not be read: its descriptors are expected on disk."""

    def rgb(self, i: int) -> np.ndarray:
        raise AssertionError(f"map frame {i} described again")


def test_eval_prepares_the_agents_place_descriptors_once_per_map_run(tmp_path):
    from pixelloop_bench.agents.registry import load_agent_spec
    from pixelloop_bench.eval.pipeline import prepare_agents
    from pixelloop_bench.paths import repo_root

    spec = load_agent_spec(repo_root() / "baselines" / "pixelloop.yaml")
    oracle = load_agent_spec(repo_root() / "baselines" / "oracle.yaml")  # has no hook
    rgbs = [textured(s) for s in range(3)]
    prepare_agents(ImageRun(rgbs), [spec, spec.with_options(loop_source="none"), oracle], tmp_path)
    names = sorted(p.name for p in (tmp_path / "localization").glob("[!.]*-vlad*"))
    assert len(names) == 2 and "-w80-" in names[1]  # the default ranks by both
    # an episode's localizer now loads them instead of describing the map frames
    navmap = SimpleNamespace(run=_Unreadable(rgbs), shared={}, cache_dir=tmp_path)
    config = make_agent(spec).localizer_config
    loc = VisualLocalizer(navmap, object(), config)
    for name in place_descriptor_names(config):
        expected = DenseVlad(rgbs, None, PLACE_DESCRIPTORS[name]).map
        np.testing.assert_array_equal(loc.place_descriptor(name).map, expected)
