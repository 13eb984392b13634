"""The package's layout keeps the rule of docs/architecture.md: each module belongs to one
layer, imports only from its own layer or those below it, and no import cycle exists (read
with ``ast`` from the source, lazy imports inside functions included)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "millacoustic"


def layers(text: str) -> dict[str, int]:
    """``{module-or-package prefix: rank}`` from the layer table of docs/architecture.md
    (rows ``| rank | name | modules |``, the modules as `code`, lowest rank first)."""
    table = text.split("<!-- layers -->")[1]
    out: dict[str, int] = {}
    for row in table.splitlines():
        m = re.match(r"\|\s*(\d+)\s*\|[^|]*\|(.*)\|", row)
        if m:
            for name in re.findall(r"`([\w.]+)`", m.group(2)):
                assert name not in out, f"{name} is in two layers"
                out[name] = int(m.group(1))
    return out


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """The millacoustic modules ``path`` imports, as dotted names (``from . import x`` of a
    submodule names the submodule)."""
    return parse_imports(path.read_text(), module_name(path), path.name == "__init__.py")


def parse_imports(source: str, name: str, is_package: bool) -> set[str]:
    """:func:`imports` of the source text of module ``name``."""
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(source, name)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("millacoustic")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("millacoustic"):
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                is_module = (ROOT / Path(*sub.split("."))).with_suffix(".py").exists() or (
                    ROOT / Path(*sub.split(".")) / "__init__.py"
                ).exists()
                found.add(sub if is_module else target)
    return found


def rank_of(module: str, table: dict[str, int]) -> int | None:
    """The rank of the longest table entry that is ``module`` or a package above it."""
    rel = module.removeprefix("millacoustic").lstrip(".") or "__init__"
    best = None
    for name, rank in table.items():
        if rel == name or rel.startswith(name + "."):
            if best is None or len(name) > len(best[0]):
                best = (name, rank)
    return None if best is None else best[1]


def graph() -> dict[str, set[str]]:
    return {module_name(p): imports(p) for p in sorted(PKG.rglob("*.py"))}


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (or a self-import)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in g.get(v, ()):
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


@pytest.fixture(scope="module")
def table():
    return layers((ROOT / "docs" / "architecture.md").read_text())


def test_every_module_has_a_layer(table):
    missing = [m for m in graph() if rank_of(m, table) is None]
    assert not missing, f"modules in no layer of docs/architecture.md: {missing}"


def test_no_module_imports_a_layer_above_its_own(table):
    bad = []
    for mod, targets in graph().items():
        r = rank_of(mod, table)
        for t in sorted(targets):
            rt = rank_of(t, table)
            if rt is not None and r is not None and rt > r:
                bad.append(f"{mod} (layer {r}) imports {t} (layer {rt})")
    assert not bad, "\n".join(bad)


def test_no_import_cycles():
    found = cycles(graph())
    assert not found, found


def test_the_checks_can_fail(table):
    # a made-up graph with an upward import and a cycle: both are found
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"d"}}) == [["a", "b", "c"], ["d"]]
    assert rank_of("millacoustic.inverse.infer", table) < rank_of("millacoustic.report", table)
    assert rank_of("millacoustic.dem.stage", table) > rank_of("millacoustic.dem.step", table)
    src = "from ..report import write_report\nfrom . import library\nimport numpy\n"
    found = parse_imports(src, "millacoustic.inverse.infer", False)
    assert found == {"millacoustic.report", "millacoustic.inverse.library"}
