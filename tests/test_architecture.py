"""The package's shape: no import cycles, typed core signatures, a short track(), the documented
DOF table, no pointer outside the repository, explicit __all__."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "swarmcap"



def _module_names() -> dict[str, Path]:
    """Dotted name → file of every module of the package (``__init__`` = the package)."""
    out = {}
    for path in sorted((SRC / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(name: str, path: Path, modules: set[str]) -> set[str]:
    """Swarmcap modules that ``name`` imports anywhere in its file (function bodies included,
    relative imports resolved; ``if TYPE_CHECKING:`` blocks left out: they never run)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and _is_type_checking(node):
            skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    found: set[str] = set()

    def add(target: str) -> None:
        # the deepest swarmcap module the dotted name names
        parts = target.split(".")
        for k in range(len(parts), 0, -1):
            cand = ".".join(parts[:k])
            if cand in modules:
                found.add(cand)
                return

    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for a in node.names:
                add(a.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                pkg = base[:len(base) - (node.level - 1)] if node.level > 1 else base
                mod = ".".join(pkg + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for a in node.names:
                sub = f"{mod}.{a.name}"
                if sub in modules:        # "from swarmcap.body import kinematics"
                    found.add(sub)
                else:
                    add(mod)
    found.discard(name)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module → the swarmcap modules it imports."""
    mods = _module_names()
    names = set(mods)
    return {m: _imports(m, p, names) for m, p in mods.items()}


def _cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[frozenset[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(frozenset(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_graph_sees_imports_inside_functions_and_relative_ones(tmp_path: Path) -> None:
    pkg = tmp_path / "swarmcap" / "sub"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from . import b\n    from .b import x\n")
    (pkg / "b.py").write_text("from swarmcap.sub.a import f\nfrom typing import TYPE_CHECKING\n"
                              "if TYPE_CHECKING:\n    from swarmcap.sub import c\n")
    (pkg / "c.py").write_text("")
    mods = {"swarmcap.sub", "swarmcap.sub.a", "swarmcap.sub.b", "swarmcap.sub.c"}
    assert _imports("swarmcap.sub.a", pkg / "a.py", mods) == {"swarmcap.sub.b"}
    assert _imports("swarmcap.sub.b", pkg / "b.py", mods) == {"swarmcap.sub.a"}
    graph = {m: _imports(m, pkg / f"{m.rsplit('.', 1)[1]}.py", mods) for m in mods
             if m != "swarmcap.sub"}
    graph["swarmcap.sub"] = set()
    assert _cycles(graph) == [frozenset({"swarmcap.sub.a", "swarmcap.sub.b"})]


def test_no_import_cycles() -> None:
    graph = import_graph()
    assert "swarmcap.body.kinematics" in graph["swarmcap.ik.model"]
    cycles = _cycles(graph)
    unknown = [sorted(c) for c in cycles]
    assert not unknown, f"import cycles among swarmcap modules: {unknown}"


def test_documented_dof_table_matches_the_code() -> None:
    from swarmcap.body.skeleton import DOFS

    text = (SRC.parent / "docs" / "CONVENTIONS.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| (\d+) \| `(\w+)` \| (m|rad) \| (\S+) \| (\S+) \| (\w+) \| (\w+) \|$",
                      text, flags=re.MULTILINE)
    assert len(rows) == len(DOFS)
    for (i, name, unit, lo, hi, group, seg), d in zip(rows, DOFS, strict=True):
        scale = 1.0 if unit == "m" else float(np.rad2deg(1.0))
        assert (int(i), name, unit, group, seg) == (DOFS.index(d), d.name, d.unit, d.group,
                                                    d.segment)
        assert abs(float(lo) - d.lower * scale) < 0.5 and abs(float(hi) - d.upper * scale) < 0.5


def test_pelvis_slices_name_the_pelvis_dofs() -> None:
    from swarmcap.body.skeleton import (
        DOF_NAMES,
        PELVIS_DOFS,
        PELVIS_ROTATION,
        PELVIS_TRANSLATION,
        PELVIS_XY,
    )

    assert DOF_NAMES[PELVIS_TRANSLATION] == ("pelvis_tx", "pelvis_ty", "pelvis_tz")
    assert DOF_NAMES[PELVIS_ROTATION] == ("pelvis_yaw", "pelvis_pitch", "pelvis_roll")
    assert DOF_NAMES[PELVIS_DOFS] == DOF_NAMES[PELVIS_TRANSLATION] + DOF_NAMES[PELVIS_ROTATION]
    assert DOF_NAMES[PELVIS_XY] == ("pelvis_tx", "pelvis_ty")


def test_no_code_comment_points_outside_the_repository() -> None:
    bad = []
    for path in sorted((SRC / PACKAGE).rglob("*.py")):
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if re.search(r"shared/|DESIGN\.md|/work/", line):
                bad.append(f"{path.relative_to(SRC)}:{k}: {line.strip()}")
    assert not bad, "\n".join(bad)


def test_every_subpackage_has_an_explicit_all() -> None:
    import importlib

    for init in sorted((SRC / PACKAGE).glob("*/__init__.py")):
        name = f"{PACKAGE}.{init.parent.name}"
        pkg = importlib.import_module(name)
        assert isinstance(getattr(pkg, "__all__", None), list), f"{name} has no __all__"
        for item in pkg.__all__:
            if not hasattr(pkg, item):
                importlib.import_module(f"{name}.{item}")   # a submodule, imported on use


def test_core_signatures_take_no_any_or_object() -> None:
    """No ``Any``/``object`` parameter in track/, cues/, fitness/, optim/ (Protocols instead)."""
    bad = []
    for sub in ("track", "cues", "fitness", "optim"):
        for path in sorted((SRC / PACKAGE / sub).glob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    continue
                a = node.args
                args = [*a.posonlyargs, *a.args, *a.kwonlyargs,
                        *(x for x in (a.vararg, a.kwarg) if x is not None)]
                for arg in args:
                    if arg.annotation is None:
                        continue
                    words = set(re.findall(r"\w+", ast.unparse(arg.annotation)))
                    if words & {"Any", "object"}:
                        bad.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name}"
                                   f"({arg.arg}: {ast.unparse(arg.annotation)})")
    assert not bad, "\n".join(bad)


def test_track_fits_on_a_screen() -> None:
    """The frame loop's entry point stays short: ``track()`` ≤ 60 lines, docstring included."""
    path = SRC / PACKAGE / "track" / "loop.py"
    fn = next(n for n in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
              if isinstance(n, ast.FunctionDef) and n.name == "track")
    assert fn.end_lineno is not None
    assert fn.end_lineno - fn.lineno + 1 <= 60
