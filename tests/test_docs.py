"""The user guide and the docs stay true: generated pages equal the code, every command in
the README parses, every link exists, the headline table is the reference run's."""

from __future__ import annotations

import re
import shlex

import pandas as pd
import pytest

from pixelloop_bench.cli import build_parser
from pixelloop_bench.paths import repo_root
from pixelloop_bench.settings_doc import field_comments, settings_markdown

ROOT = repo_root()
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))


def test_settings_page_is_generated_from_the_code():
    assert (ROOT / "docs" / "settings.md").read_text() == settings_markdown(), (
        "docs/settings.md is stale: python -m pixelloop_bench.settings_doc > docs/settings.md"
    )


def test_field_comments_are_read_from_the_source():
    from pixelloop_bench.scenes.spec import NavSpec

    assert field_comments(NavSpec)["cell_size"] == "metres per grid cell"


def _code_blocks(text: str) -> list[str]:
    return re.findall(r"```(?:bash|sh)\n(.*?)```", text, flags=re.S)


def _commands(text: str) -> list[list[str]]:
    """Every `pixelloop-bench ...` line of the shell blocks, without its comment."""
    out = []
    for block in _code_blocks(text):
        for line in block.splitlines():
            line = line.split(" #")[0].strip()
            if "pixelloop-bench " in line:
                words = shlex.split(line[line.index("pixelloop-bench ") :])
                out.append(words[1:])
    return out


def test_readme_is_a_guide_of_about_250_lines():
    text = README.read_text()
    assert len(text.splitlines()) <= 260 and len(text.encode()) <= 25_000


@pytest.mark.parametrize("path", [README, *DOCS], ids=lambda p: p.name)
def test_every_command_parses(path):
    parser = build_parser()
    for words in _commands(path.read_text()):
        try:
            parser.parse_args(words)
        except SystemExit as exc:
            raise AssertionError(f"{path.name}: `pixelloop-bench {' '.join(words)}`") from exc


def test_readme_make_targets_exist():
    makefile = (ROOT / "Makefile").read_text()
    targets = set(re.findall(r"^([a-z][\w-]*):", makefile, flags=re.M))
    for block in _code_blocks(README.read_text()):
        for target in re.findall(r"^\s*make ([a-z][\w-]*)", block, flags=re.M):
            assert target in targets, target


@pytest.mark.parametrize("path", [README, *DOCS, ROOT / "results" / "README.md"], ids=str)
def test_every_link_exists(path):
    for link in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", path.read_text()):
        if link.startswith(("http://", "https://")):
            continue
        assert (path.parent / link).exists(), f"{path.name}: broken link {link}"


def test_headline_table_is_the_reference_run():
    """Each row of the README's headline table equals results/reference/nav.csv."""
    text = README.read_text()
    block = text[text.index("<!-- headline -->") : text.index("<!-- /headline -->")]
    rows = [r for r in block.splitlines() if r.startswith("| ") and "---" not in r][1:]
    table = pd.read_csv(ROOT / "results" / "reference" / "nav.csv", keep_default_na=False)
    table = table[table["episodes_set"] == "all"]
    assert len(rows) == len(table)
    for row, (_, ref) in zip(rows, table.iterrows(), strict=True):
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[1] == ref["loops"] and (cells[2] == "no") == (
            ref["loops"] != "GT-Covisibility"
        )
        assert not ref["privileged"]  # the headline rows use no ground-truth perception
        for cell, metric in zip(cells[3:7], ("SR", "SPL-A", "SPL-S", "SSPL"), strict=True):
            assert float(cell) == pytest.approx(ref[metric], abs=0.051), metric


def test_results_index_names_every_folder():
    index = (ROOT / "results" / "README.md").read_text()
    results = ROOT / "results"
    names = [p.name for p in results.iterdir() if p.is_dir() and p.name != "archive"]
    names += [f"archive/{p.name}" for p in (results / "archive").iterdir() if p.is_dir()]
    rows = {line.split("|")[1].strip() for line in index.splitlines() if line.startswith("| `")}
    for name in names:
        assert f"`{name}`" in rows, f"results/README.md has no row for {name}"


def test_readme_python_snippet_runs(monkeypatch, cache_dir, bench_scene):
    """The environment quick start, as written (scenes from the tests' cache)."""
    text = README.read_text()
    snippet = re.findall(r"```python\n(.*?)```", text, flags=re.S)[0]
    monkeypatch.setenv("PIXELLOOP_BENCH_CACHE", str(cache_dir))
    scope: dict = {}
    exec(compile(snippet, "README.md", "exec"), scope)
    assert scope["obs"]["rgb"].shape == (120, 160, 3)
    assert set(scope["info"]) >= {"pose", "geodesic_distance", "collided", "steps"}
    scope["env"].close()
