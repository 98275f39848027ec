"""Tests for the procedural texture library (determinism, API contract, detail and scale)."""

from __future__ import annotations

from functools import cache

import cv2
import numpy as np
import pytest

from pixelloop_bench.scenes.textures import (
    MATERIALS,
    Palette,
    make_texture,
    random_palette,
)

TEXEL = 0.015  # metres per texel used by the detail checks
CROP_H, CROP_W = 120, 160  # the smallest camera resolution
SIFT = cv2.SIFT_create()


def palette_for(material: str, seed: int) -> Palette:
    """A reproducible random palette for a material."""
    return random_palette(np.random.Generator(np.random.PCG64(1000 + seed)), material)


@cache
def texture(material: str, seed: int, size: int = 512, texel: float = TEXEL) -> np.ndarray:
    """Cached (read-only) texture so several tests can share one generation."""
    img = make_texture(material, size, size, palette_for(material, seed), seed, texel)
    img.flags.writeable = False
    return img


def crop(img: np.ndarray, y: int, x: int) -> np.ndarray:
    """A camera-sized 160x120 grey crop of a texture (1 texel = 1 pixel)."""
    return cv2.cvtColor(img[y : y + CROP_H, x : x + CROP_W], cv2.COLOR_RGB2GRAY)


def sift_count(grey: np.ndarray) -> int:
    """Number of SIFT keypoints OpenCV finds in a grey image."""
    return len(SIFT.detect(grey, None))


def mutual_matches(a: np.ndarray, b: np.ndarray, ratio: float = 0.75) -> int:
    """Number of SIFT matches passing Lowe's ratio test in both directions and agreeing."""
    _, da = SIFT.detectAndCompute(a, None)
    _, db = SIFT.detectAndCompute(b, None)
    if da is None or db is None or len(da) < 2 or len(db) < 2:
        return 0
    matcher = cv2.BFMatcher(cv2.NORM_L2)

    def good(q: np.ndarray, t: np.ndarray) -> dict[int, int]:
        pairs = matcher.knnMatch(q, t, k=2)
        return {m.queryIdx: m.trainIdx for m, n in pairs if m.distance < ratio * n.distance}

    forward, backward = good(da, db), good(db, da)
    return sum(1 for q, t in forward.items() if backward.get(t) == q)


def dominant_period(img: np.ndarray, axis: int) -> float:
    """Period in texels of the strongest repeating structure along an image axis.

    The mean profile along `axis` is high-passed, so joints (seams, grout, mortar) dominate.
    The first strong autocorrelation peak gives a rough period (slightly blurred so that a
    non-integer period does not split its peak), refined on a far harmonic.
    """
    grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY).astype(np.float64)
    profile = grey.mean(axis=1 - axis)
    smooth = np.convolve(profile, np.ones(7) / 7.0, mode="same")
    blur = np.array([1.0, 2.0, 3.0, 2.0, 1.0]) / 9.0
    energy = np.convolve((profile - smooth)[4:-4], blur, mode="same")
    energy -= energy.mean()
    n = len(energy)
    ac = np.correlate(energy, energy, mode="full")[n - 1 :]
    lo, hi = 4, n // 4
    strong = 0.4 * ac[lo:hi].max()
    peaks = [i for i in range(lo, hi) if ac[i] >= strong and ac[i - 1] <= ac[i] >= ac[i + 1]]
    period = float(peaks[0])
    k = 2
    while k * period + 3 < n // 2:  # refine on harmonics 2, 4, 8, ...
        start = int(round(k * period)) - 2
        i = start + int(np.argmax(ac[start : start + 5]))
        left, mid, right = ac[i - 1], ac[i], ac[i + 1]
        curve = left - 2.0 * mid + right
        period = (i + (0.5 * (left - right) / curve if curve < 0 else 0.0)) / k
        k *= 2
    return period


# --------------------------------------------------------------------------- API contract


def test_materials_cover_the_required_set() -> None:
    required = {
        "wood_planks",
        "tiles",
        "carpet",
        "concrete",
        "plaster",
        "wallpaper",
        "brick",
        "panels",
        "ceiling",
        "wood",
        "fabric",
        "metal",
        "laminate",
    }
    assert required <= set(MATERIALS)


@pytest.mark.parametrize("material", MATERIALS)
def test_shape_dtype_and_layout(material: str) -> None:
    img = make_texture(material, 37, 23, palette_for(material, 0), 5, TEXEL)
    assert img.shape == (23, 37, 3)
    assert img.dtype == np.uint8
    assert img.flags.c_contiguous
    one = make_texture(material, 1, 1, palette_for(material, 0), 5, TEXEL, decals=True)
    assert one.shape == (1, 1, 3)


@pytest.mark.parametrize("material", MATERIALS)
@pytest.mark.parametrize("decals", [False, True])
def test_deterministic_byte_identical(material: str, decals: bool) -> None:
    args = (material, 200, 150, palette_for(material, 3), 1234, TEXEL, decals)
    first, second = make_texture(*args), make_texture(*args)
    assert first.tobytes() == second.tobytes()


@pytest.mark.parametrize("material", MATERIALS)
def test_different_seeds_give_different_images(material: str) -> None:
    pal = palette_for(material, 0)
    a = make_texture(material, 256, 256, pal, 1, TEXEL)
    b = make_texture(material, 256, 256, pal, 2, TEXEL)
    assert np.mean(np.abs(a.astype(np.int16) - b.astype(np.int16))) > 4.0
    # Not a shifted copy either: the same place on two surfaces looks unrelated.
    assert mutual_matches(crop(a, 60, 40), crop(b, 60, 40)) < 10


def test_decals_add_content() -> None:
    pal = palette_for("plaster", 0)
    plain = make_texture("plaster", 512, 512, pal, 7, TEXEL)
    decorated = make_texture("plaster", 512, 512, pal, 7, TEXEL, decals=True)
    changed = np.any(plain != decorated, axis=2)
    assert 0.01 < changed.mean() < 0.6  # occasional decals, not a repaint


def test_large_texture_works() -> None:
    img = make_texture("brick", 2048, 2048, palette_for("brick", 0), 0, 0.01, decals=True)
    assert img.shape == (2048, 2048, 3)
    assert img.std() > 5.0


# --------------------------------------------------------------------------- bad arguments


def test_unknown_material_names_the_allowed_values() -> None:
    with pytest.raises(ValueError, match="material") as err:
        make_texture("marble_floor", 8, 8, palette_for("tiles", 0), 0, TEXEL)
    assert "wood_planks" in str(err.value) and "laminate" in str(err.value)
    with pytest.raises(ValueError, match="material"):
        random_palette(np.random.Generator(np.random.PCG64(0)), "unobtainium")


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"width": 0}, "width"),
        ({"width": -5}, "width"),
        ({"width": 2.5}, "width"),
        ({"height": 0}, "height"),
        ({"texel_size": 0.0}, "texel_size"),
        ({"texel_size": -0.01}, "texel_size"),
        ({"texel_size": float("nan")}, "texel_size"),
        ({"texel_size": float("inf")}, "texel_size"),
        ({"seed": "abc"}, "seed"),
    ],
)
def test_bad_arguments_raise(kwargs: dict[str, object], name: str) -> None:
    args: dict[str, object] = {
        "material": "plaster",
        "width": 16,
        "height": 16,
        "palette": palette_for("plaster", 0),
        "seed": 0,
        "texel_size": TEXEL,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        make_texture(**args)  # type: ignore[arg-type]


def test_palette_validation() -> None:
    with pytest.raises(ValueError, match="base"):
        Palette((300, 0, 0), (0, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match="detail"):
        Palette((0, 0, 0), (0, 0, 0), (1, 2))  # type: ignore[arg-type]


@pytest.mark.parametrize("material", MATERIALS)
def test_random_palette_is_plausible_and_reproducible(material: str) -> None:
    first = random_palette(np.random.Generator(np.random.PCG64(9)), material)
    again = random_palette(np.random.Generator(np.random.PCG64(9)), material)
    assert first == again
    for colour in (first.base, first.accent, first.detail):
        assert all(0 <= c <= 255 for c in colour)


def test_palette_hues_suit_the_material() -> None:
    rng = np.random.Generator(np.random.PCG64(4))
    for _ in range(20):
        r, g, b = random_palette(rng, "wood_planks").base
        assert r >= g >= b  # browns and greyed browns
        assert min(random_palette(rng, "plaster").base) > 170  # light tints


# --------------------------------------------------------------------------- detail and scale


@pytest.mark.parametrize("material", MATERIALS)
def test_every_material_has_many_sift_keypoints(material: str) -> None:
    counts = [
        sift_count(crop(texture(material, seed), y, x))
        for seed in range(3)
        for y, x in ((0, 0), (200, 300), (380, 120))
    ]
    assert min(counts) >= 30, counts


@pytest.mark.parametrize("material", MATERIALS)
def test_crops_from_different_places_do_not_match(material: str) -> None:
    img = texture(material, 0)
    a, b, c = crop(img, 0, 0), crop(img, 250, 300), crop(img, 130, 170)
    assert max(mutual_matches(a, b), mutual_matches(a, c), mutual_matches(b, c)) < 10
    # Sanity check of the helper: a crop does match itself.
    assert mutual_matches(a, a) >= 20


@pytest.mark.parametrize(
    ("material", "texel", "metres"),
    [
        ("wood_planks", 0.01, (0.09, 0.22)),  # plank width: rows of planks along y
        ("tiles", 0.01, (0.2, 0.6)),  # tile size
        ("brick", 0.005, (0.063, 0.099)),  # course height: brick + mortar
    ],
)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pattern_period_follows_texel_size(
    material: str, texel: float, metres: tuple[float, float], seed: int
) -> None:
    fine = dominant_period(texture(material, seed, 640, texel), axis=0)
    coarse = dominant_period(texture(material, seed, 640, 2.0 * texel), axis=0)
    assert fine / coarse == pytest.approx(2.0, rel=0.1)
    # The period is a physical size in metres, within the material's documented range.
    assert metres[0] * 0.95 <= fine * texel <= metres[1] * 1.05


@pytest.mark.parametrize("material", ["wood_planks", "brick"])
def test_oriented_patterns_run_along_x(material: str) -> None:
    grey = cv2.cvtColor(texture(material, 0), cv2.COLOR_RGB2GRAY).astype(np.float64)
    # Joints running along x make whole rows dark or light, so row means vary far more
    # than column means.
    assert grey.mean(axis=1).std() > 1.5 * grey.mean(axis=0).std()
