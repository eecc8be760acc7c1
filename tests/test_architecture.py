"""The package's imports follow its architecture map (docs/ARCHITECTURE.md).

Every module is in the map and in ``attainment_lite/__init__.py``'s list; each
imports only the modules its row allows; the imports form no cycle; and no science
module imports the book machinery or the command line.
"""

from __future__ import annotations

import ast
import re

import pytest

from conftest import ROOT

PACKAGE = ROOT / "attainment_lite"
MAP = ROOT / "docs" / "ARCHITECTURE.md"
ENTRY_POINTS = {"cli", "booktools"}


def _modules() -> dict[str, list]:
    """Module name -> source files (a subpackage, such as booktools, is one module of the map)."""
    out: dict[str, list] = {}
    for path in sorted(PACKAGE.glob("*.py")):
        if path.name != "__init__.py":
            out[path.stem] = [path]
    for init in sorted(PACKAGE.glob("*/__init__.py")):
        out[init.parent.name] = sorted(init.parent.glob("*.py"))
    return out


def _imports(path, *, in_subpackage: bool = False) -> set[str]:
    """The package's modules that a file imports, at any depth of the file (inside functions too)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    in_sub = in_subpackage
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                # resolve relative to the package root: "." in the root, ".." in booktools
                root_level = 2 if in_sub else 1
                if node.level == root_level - 1:  # from .x inside a subpackage: itself
                    found.add(path.parent.name)
                    continue
                head = (node.module or "").split(".")[0]
                found.update([head] if head else [a.name for a in node.names])
            elif (node.module or "").startswith("attainment_lite."):
                found.add(node.module.split(".")[1])
            elif node.module == "attainment_lite":
                found.update(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("attainment_lite."):
                    found.add(alias.name.split(".")[1])
    return found - {"__version__"}


def _map() -> dict[str, set[str]]:
    rows = re.findall(r"^\| `([a-z_]+)` \| [^|]+ \| ([^|]+) \|$", MAP.read_text(encoding="utf-8"), re.M)
    science = {name for name, _ in rows} - ENTRY_POINTS
    allowed = {}
    for name, cell in rows:
        names = set(re.findall(r"`([a-z_]+)`", cell))
        if "any science module" in cell:
            names |= science
        allowed[name] = names
    return allowed


MODULES = _modules()
ALLOWED = _map()
IMPORTS = {name: set().union(*(_imports(p, in_subpackage=p.parent != PACKAGE) for p in files)) - {name}
           for name, files in MODULES.items()}


def test_every_module_is_in_the_map_and_the_map_names_no_missing_module():
    assert set(MODULES) == set(ALLOWED), (
        f"in the package, not the map: {sorted(set(MODULES) - set(ALLOWED))}; "
        f"in the map, not the package: {sorted(set(ALLOWED) - set(MODULES))}")


def test_the_package_docstring_names_every_module():
    doc = ast.get_docstring(ast.parse((PACKAGE / "__init__.py").read_text(encoding="utf-8")))
    named = set(re.findall(r"``([a-z_]+)``", doc))
    assert set(MODULES) <= named, f"attainment_lite/__init__.py does not name {sorted(set(MODULES) - named)}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_imports_only_what_the_map_allows(module):
    extra = IMPORTS[module] - ALLOWED.get(module, set())
    assert not extra, f"{module} imports {sorted(extra)}, which docs/ARCHITECTURE.md does not allow it"


def test_science_modules_never_import_the_entry_points():
    offenders = {m: IMPORTS[m] & ENTRY_POINTS for m in MODULES if m not in ENTRY_POINTS and IMPORTS[m] & ENTRY_POINTS}
    assert not offenders, offenders


def test_the_imports_form_no_cycle():
    state: dict[str, int] = {}  # 1 = on the current path, 2 = done

    def visit(node, path):
        state[node] = 1
        for nxt in sorted(IMPORTS.get(node, ())):
            if state.get(nxt) == 1:
                raise AssertionError("import cycle: " + " -> ".join(path + [node, nxt]))
            if nxt in MODULES and state.get(nxt) is None:
                visit(nxt, path + [node])
        state[node] = 2

    for module in sorted(MODULES):
        if state.get(module) is None:
            visit(module, [])


def test_the_map_check_sees_a_forbidden_import(tmp_path):
    """Negative control: a deferred import that the map forbids (space may import nothing) is found."""
    copy = tmp_path / "space.py"
    copy.write_text((PACKAGE / "space.py").read_text(encoding="utf-8")
                    + "\n\ndef _f():\n    from .regions import PerformanceModel\n", encoding="utf-8")
    assert "regions" in _imports(copy) and "regions" not in ALLOWED["space"]
