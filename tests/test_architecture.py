"""The package's imports follow its architecture map (docs/ARCHITECTURE.md), module by module.

The map is a sequence of layers (its sections, top of the page first), each a table of
modules by dotted name (``sim.world``). Every module of the package is in the map; each
imports only what its row allows; every permission is used; every permission names a
module below its row (an earlier layer, or an earlier row of the same layer); the
imports form no cycle; no science module imports the entry points; a subpackage's
``__init__`` imports only its own modules; the package docstring names every room.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from conftest import ROOT

PACKAGE = ROOT / "attainment_lite"
MAP = ROOT / "docs" / "ARCHITECTURE.md"
ENTRY_POINTS = ("cli", "booktools")
_ROW = re.compile(r"^\| `([a-z_.]+)` \| [^|]+ \| ([^|]+) \|$")


def _name(path: Path) -> str:
    """``attainment_lite/sim/world.py`` -> ``sim.world``; a subpackage's ``__init__`` -> ``sim``."""
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


FILES = {_name(p): p for p in sorted(PACKAGE.rglob("*.py")) if p != PACKAGE / "__init__.py"}
SUBPACKAGES = {_name(p) for p in PACKAGE.glob("*/__init__.py")}
MODULES = {name: path for name, path in FILES.items() if name not in SUBPACKAGES}


def _resolve(path: Path, node: ast.ImportFrom) -> set[str]:
    """The package's modules an ``ImportFrom`` names (``from . import designs`` names ``runs.designs``)."""
    here = list(path.relative_to(PACKAGE).parts[:-1])
    if node.level:
        base = here[:len(here) - (node.level - 1)] if node.level > 1 else here
    elif (node.module or "").split(".")[0] == "attainment_lite":
        base = []
    else:
        return set()
    module = (node.module or "").split(".")
    if not node.level:
        module = module[1:]
    full = base + [m for m in module if m]
    found = set()
    for alias in node.names:
        candidate = ".".join(full + [alias.name])
        found.add(candidate if candidate in FILES else ".".join(full))
    return found - {""}


def imports_of(path: Path) -> set[str]:
    """The package's modules a file imports, at any depth of the file (inside functions too)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            found |= _resolve(path, node)
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".", 1)[1] for a in node.names if a.name.startswith("attainment_lite.")}
    return found - {_name(path)}


def read_map(text: str) -> tuple[dict[str, set[str]], dict[str, tuple[int, int]], set[str]]:
    """(module -> allowed modules, module -> (layer, row), modules allowed "any science module")."""
    allowed, position, wildcard = {}, {}, set()
    layer = row = 0
    for line in text.splitlines():
        if line.startswith("## "):
            layer, row = layer + 1, 0
            continue
        m = _ROW.match(line)
        if not m:
            continue
        name, cell = m.groups()
        allowed[name] = set(re.findall(r"`([a-z_.]+)`", cell))
        if "any science module" in cell:
            wildcard.add(name)
        position[name] = (layer, row)
        row += 1
    return allowed, position, wildcard


def _is_entry_point(name: str) -> bool:
    return name.split(".")[0] in ENTRY_POINTS


ALLOWED, POSITION, WILDCARD = read_map(MAP.read_text(encoding="utf-8"))
SCIENCE = {m for m in MODULES if not _is_entry_point(m)}
IMPORTS = {name: imports_of(path) for name, path in FILES.items()}


def _allowed(module: str) -> set[str]:
    return ALLOWED.get(module, set()) | (SCIENCE if module in WILDCARD else set())


def test_every_module_is_in_the_map_and_the_map_names_no_missing_module():
    assert set(MODULES) == set(ALLOWED), (
        f"in the package, not the map: {sorted(set(MODULES) - set(ALLOWED))}; "
        f"in the map, not the package: {sorted(set(ALLOWED) - set(MODULES))}")


def test_the_map_goes_one_level_deeper_than_the_rooms():
    """The rooms are subpackages whose modules each have a row, not one row per room."""
    assert {"sim", "runs", "features", "regions", "fixes", "mapping", "discrepancy", "booktools"} <= SUBPACKAGES
    assert all(any(m.startswith(f"{s}.") for m in ALLOWED) for s in SUBPACKAGES)


def test_the_package_docstring_names_every_room_and_top_level_module():
    doc = ast.get_docstring(ast.parse((PACKAGE / "__init__.py").read_text(encoding="utf-8")))
    named = set(re.findall(r"``([a-z_]+)``", doc))
    rooms = {m for m in FILES if "." not in m}
    assert rooms <= named, f"attainment_lite/__init__.py does not name {sorted(rooms - named)}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_imports_only_what_the_map_allows(module):
    extra = IMPORTS[module] - _allowed(module)
    assert not extra, f"{module} imports {sorted(extra)}, which docs/ARCHITECTURE.md does not allow it"


@pytest.mark.parametrize("module", sorted(set(ALLOWED) - WILDCARD))
def test_every_permission_in_the_map_is_used(module):
    unused = ALLOWED[module] - IMPORTS.get(module, set())
    assert not unused, f"docs/ARCHITECTURE.md lets {module} import {sorted(unused)}, which it does not"


@pytest.mark.parametrize("module", sorted(set(ALLOWED) - WILDCARD))
def test_every_permission_points_below_its_row(module):
    """Layer order: earlier layers, or earlier rows of the module's own layer."""
    unknown = ALLOWED[module] - set(POSITION)
    assert not unknown, f"{module}'s row allows {sorted(unknown)}, which the map does not list"
    above = sorted(m for m in ALLOWED[module] if POSITION[m] >= POSITION[module])
    assert not above, f"{module}'s row allows {above}, which the map places at or above it"


@pytest.mark.parametrize("package", sorted(SUBPACKAGES))
def test_a_subpackage_init_imports_only_its_own_modules(package):
    foreign = {m for m in IMPORTS[package] if not m.startswith(f"{package}.")}
    assert not foreign, f"{package}/__init__.py imports {sorted(foreign)}"


def test_science_modules_never_import_the_entry_points():
    offenders = {m: sorted(i for i in IMPORTS[m] if _is_entry_point(i)) for m in SCIENCE}
    assert not {m: v for m, v in offenders.items() if v}


def test_the_imports_form_no_cycle():
    state: dict[str, int] = {}  # 1 = on the current path, 2 = done

    def visit(node, path):
        state[node] = 1
        for nxt in sorted(IMPORTS.get(node, ())):
            if state.get(nxt) == 1:
                raise AssertionError("import cycle: " + " -> ".join(path + [node, nxt]))
            if nxt in FILES and state.get(nxt) is None:
                visit(nxt, path + [node])
        state[node] = 2

    for module in sorted(FILES):
        if state.get(module) is None:
            visit(module, [])


def test_the_map_check_sees_a_forbidden_deferred_import(tmp_path):
    """Negative control: a deferred import the map forbids (space may import nothing) is found."""
    copy = tmp_path / "attainment_lite" / "space.py"
    copy.parent.mkdir()
    copy.write_text(MODULES["space"].read_text(encoding="utf-8")
                    + "\n\ndef _f():\n    from .regions.performance_model import PerformanceModel\n", encoding="utf-8")
    global PACKAGE
    saved, PACKAGE = PACKAGE, copy.parent
    try:
        found = imports_of(copy)
    finally:
        PACKAGE = saved
    assert "regions.performance_model" in found and "regions.performance_model" not in ALLOWED["space"]


def test_the_layer_check_sees_a_permission_pointing_up():
    """Negative control: a row that allows a module of a later layer is caught by the order check."""
    text = MAP.read_text(encoding="utf-8").replace(
        "| `sim.world` | the PyBullet world: ground, ramp, ice patch, Husky, cameras, rendering | `validation` |",
        "| `sim.world` | the PyBullet world | `validation`, `runs.sweep` |")
    allowed, position, _ = read_map(text)
    assert any(position[m] >= position["sim.world"] for m in allowed["sim.world"])
