"""docs/settings.md, generated from the settings' dataclasses: every field with its type, its
default and the comment beside it in the source, under the class's docstring. A test checks
that the committed file equals what this module writes, so the page cannot go stale:
`python -m pixelloop_bench.settings_doc > docs/settings.md` rewrites it."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import io
import tokenize
from importlib import import_module

# (heading, where it is set, classes as "module:Class")
SECTIONS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    (
        "Scene specs",
        "the YAML files in `envs/` (or your own); each section is a block of the file",
        (
            "pixelloop_bench.scenes.spec:SceneSpec",
            "pixelloop_bench.scenes.spec:LayoutSpec",
            "pixelloop_bench.scenes.spec:FurnitureSpec",
            "pixelloop_bench.scenes.spec:AppearanceSpec",
            "pixelloop_bench.scenes.spec:MeshSpec",
            "pixelloop_bench.scenes.spec:NavSpec",
            "pixelloop_bench.scenes.spec:RouteSpec",
        ),
    ),
    (
        "Mapping routes",
        "derived per scene (`RouteConfig.for_scene`); a spec's `route:` block sets the targets",
        ("pixelloop_bench.mapping.route:RouteConfig",),
    ),
    (
        "Protocol generator",
        "the named protocols in `protocol/catalog.py`; `make-protocol --scenes` options",
        ("pixelloop_bench.protocol.generate:ProtocolConfig",),
    ),
    (
        "Agent files",
        "the YAML files in `baselines/`; `params` go to the agent class",
        ("pixelloop_bench.agents.registry:AgentSpec",),
    ),
    (
        "Loop sources",
        "the loop source's parameters (`loops` command options, agent files' loop sources)",
        (
            "pixelloop_bench.loops.gt_covisibility:CovisibilityParams",
            "pixelloop_bench.loops.detected:DetectedParams",
            "pixelloop_bench.loops.covisibility_check:CheckParams",
            "pixelloop_bench.loops.features:DenseParams",
        ),
    ),
    (
        "Localization",
        "the PixelLoop agent's `params` (see docs/agents.md)",
        ("pixelloop_bench.agents.localization:LocalizerConfig",),
    ),
)


def _resolve(ref: str) -> type:
    module, name = ref.split(":")
    return getattr(import_module(module), name)


def field_comments(cls: type) -> dict[str, str]:
    """The comment on the line that ends each field's declaration in the class source."""
    source = inspect.getsource(cls)
    comments: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = tok.string.lstrip("#").strip()
    body = ast.parse(source).body[0]
    out = {}
    for stmt in getattr(body, "body", []):
        if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
            text = comments.get(stmt.end_lineno or stmt.lineno, "")
            out[stmt.target.id] = text
    return out


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        if dataclasses.is_dataclass(value):
            return f"(section `{type(value).__name__}`)"
    else:
        return "required"
    if isinstance(value, tuple):
        value = list(value)
    return f"`{value!r}`"


def _annotation(cls: type, name: str) -> str:
    text = {f.name: f.type for f in dataclasses.fields(cls)}[name]
    return str(text).replace("|", "or")


def class_section(cls: type) -> list[str]:
    """One class as a markdown table of its fields."""
    doc = inspect.cleandoc(cls.__doc__ or "").replace("\n", " ")
    comments = field_comments(cls)
    lines = [f"### `{cls.__name__}`", "", doc, "", "| field | type | default | what it does |"]
    lines.append("|---|---|---|---|")
    for f in dataclasses.fields(cls):
        if not f.init or f.name.startswith("_"):
            continue
        what = comments.get(f.name, "").replace("|", "/")
        lines.append(f"| `{f.name}` | {_annotation(cls, f.name)} | {_default(f)} | {what} |")
    return [*lines, ""]


def settings_markdown() -> str:
    """The whole page."""
    lines = [
        "# Settings",
        "",
        "Generated from the settings' dataclasses by `python -m pixelloop_bench.settings_doc"
        " > docs/settings.md` (a test keeps this page equal to the code). Every file is "
        "loaded strictly: an unknown or misspelt key is an error naming the file and the "
        "field.",
        "",
    ]
    for heading, where, refs in SECTIONS:
        lines += [f"## {heading}", "", f"Set in {where}.", ""]
        for ref in refs:
            lines += class_section(_resolve(ref))
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    print(settings_markdown(), end="")
