"""The package's layout rules, read from the sources with ``ast`` (nothing is imported).

Rules: no import circle among ``gmss_ros`` modules; the node files (``nodes/bounds.py``,
``player.py``, ``coupling.py``) at most 300 lines; each verb module of ``gmss_ros/cli/`` at most
150 lines and listed in ``gmss_ros.cli.VERBS``; ``argparse`` (imported, or a parser's
``add_argument`` and the like called on a parser handed in) only in ``gmss_ros/cli/``; nothing
below the command line imports ``gmss_ros.cli``; no ``gmss_ros`` module imports ``test/``,
``bench/`` or ``tools/``; no ``__import__``; no module uses another module's private
(``_name``) names.

What counts as an import: every ``import`` / ``from ... import`` statement anywhere in a module
-- at module level, inside functions, under ``if TYPE_CHECKING`` -- and
``importlib.import_module`` / ``__import__`` with a constant string.  A function-level import
defers the cost of a dependency, not the dependency: two modules that import each other, even
lazily, can be neither understood, tested nor moved one without the other (the former circle
between the command line and the campaigns was made of function-level imports only).  A name
computed at run time (``import_module(f"gmss_ros.nodes.{node}")``) is not seen.  An import names
one module: ``from a.b import c`` is an edge to ``a.b.c`` when that is a module, else to ``a.b``
(a package's ``__init__`` is not added for its submodules).

"""
from __future__ import annotations

import ast
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "gmss_ros"

#: Longest allowed files.
NODE_FILES = ("bounds", "player", "coupling")
NODE_MAX_LINES = 300
VERB_MAX_LINES = 150


# ------------------------------------------------------------------ the sources
@lru_cache(maxsize=None)
def modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the package."""
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        parts = list(p.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


@lru_cache(maxsize=None)
def tree(name: str) -> ast.Module:
    p = modules()[name]
    return ast.parse(p.read_text(encoding="utf-8"), filename=str(p))


def _resolve(name: str) -> str | None:
    """The module ``name`` designates (itself, or the longest prefix that is a module)."""
    mods = modules()
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name or None


def _from_module(name: str, node: ast.ImportFrom) -> str:
    """The absolute module of ``from <module> import ...`` in module ``name``."""
    if not node.level:
        return node.module or ""
    base = name.split(".") if modules()[name].name == "__init__.py" else name.split(".")[:-1]
    base = base[:len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def imported_names(name: str) -> list[tuple[str, int]]:
    """(dotted name, line) of everything module ``name`` imports (relative imports made absolute)."""
    out = []
    for node in ast.walk(tree(name)):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            mod = _from_module(name, node)
            out += [(f"{mod}.{a.name}" if a.name != "*" else mod, node.lineno) for a in node.names]
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and ((isinstance(node.func, ast.Name) and node.func.id == "__import__")
                   or (isinstance(node.func, ast.Attribute) and node.func.attr == "import_module"))):
            out.append((node.args[0].value, node.lineno))
    return out


@lru_cache(maxsize=None)
def graph() -> dict[str, frozenset[str]]:
    """Module -> the package modules it imports."""
    g = {}
    for m in modules():
        targets = {_resolve(n) for n, _ in imported_names(m) if n == "gmss_ros" or n.startswith("gmss_ros.")}
        g[m] = frozenset(t for t in targets if t and t != m)
    return g


def circles() -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    g = graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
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
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


# ------------------------------------------------------------------ the rules
def test_the_checker_sees_circles_function_level_imports_and_private_names(tmp_path, monkeypatch):
    """Two modules that import each other (one inside a function) are one circle; private names are seen."""
    pkg = tmp_path / "gmss_ros"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from .a import x\n")
    (pkg / "sub" / "a.py").write_text("x = 1\ndef f():\n    from gmss_ros import b\n")
    (pkg / "b.py").write_text("from gmss_ros.sub.a import x\n")
    (pkg / "c.py").write_text("import importlib\nimport gmss_ros.sub.a as A\nfrom gmss_ros.b import _y\n"
                              "m = importlib.import_module('gmss_ros.b')\nA._z\n")
    monkeypatch.setattr(f"{__name__}.ROOT", tmp_path)
    monkeypatch.setattr(f"{__name__}.PKG", pkg)
    for f in (modules, tree, graph):
        f.cache_clear()
    try:
        assert graph()["gmss_ros.c"] == {"gmss_ros.b", "gmss_ros.sub.a"}
        assert graph()["gmss_ros.sub"] == {"gmss_ros.sub.a"}
        assert circles() == [["gmss_ros.b", "gmss_ros.sub.a"]]
        assert _private_uses() == {"gmss_ros.c": ["from gmss_ros.b import _y", "gmss_ros.sub.a._z"]}
    finally:
        for f in (modules, tree, graph):
            f.cache_clear()


def test_no_import_circle():
    assert not circles(), f"import circles: {circles()}"


@pytest.mark.parametrize("node", NODE_FILES)
def test_node_files_are_wiring(node):
    n = lines(PKG / "nodes" / f"{node}.py")
    assert n <= NODE_MAX_LINES, f"gmss_ros/nodes/{node}.py: {n} lines (at most {NODE_MAX_LINES})"


def test_cli_is_one_short_module_per_verb():
    """Every module of gmss_ros/cli/ but __init__, __main__ and common is a verb of VERBS, <= 150 lines."""
    cli = PKG / "cli"
    verbs = sorted(p for p in cli.glob("*.py") if p.stem not in ("__init__", "__main__", "common"))
    assert len(verbs) >= 11
    listed = set()
    for node in ast.walk(tree("gmss_ros.cli")):
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "VERBS" for t in node.targets):
            listed = {e.id for e in node.value.elts}
    too_long = {p.name: lines(p) for p in verbs if lines(p) > VERB_MAX_LINES}
    assert not too_long, f"verb modules over {VERB_MAX_LINES} lines: {too_long}"
    assert {p.stem for p in verbs} == listed, "every verb module is in gmss_ros.cli.VERBS, and only those"
    for p in verbs:
        top = {n.name for n in tree(f"gmss_ros.cli.{p.stem}").body if isinstance(n, ast.FunctionDef)}
        top |= {t.id for n in tree(f"gmss_ros.cli.{p.stem}").body if isinstance(n, ast.Assign)
                for t in n.targets if isinstance(t, ast.Name)}
        missing = {"NAME", "HELP", "DESCRIPTION", "EPILOG", "add_arguments", "main"} - top
        assert not missing, f"{p.name}: no {sorted(missing)}"


#: Parser-building calls (argparse code in a module that takes the parser as an argument, without importing it).
_PARSER_CALLS = {"add_argument", "add_argument_group", "add_mutually_exclusive_group", "add_subparsers", "parse_args"}


def _argparse_users() -> dict[str, int]:
    """Module -> first line that imports argparse or builds a parser."""
    out: dict[str, int] = {}
    for m in modules():
        hits = [line for n, line in imported_names(m) if n.split(".")[0] == "argparse"]
        hits += [node.lineno for node in ast.walk(tree(m)) if isinstance(node, ast.Call)
                 and isinstance(node.func, ast.Attribute) and node.func.attr in _PARSER_CALLS]
        if hits:
            out[m] = min(hits)
    return out


def test_argparse_only_in_the_cli():
    found = {m: line for m, line in _argparse_users().items()
             if not (m == "gmss_ros.cli" or m.startswith("gmss_ros.cli."))}
    assert not found, f"argparse code below gmss_ros/cli/ (module: first line): {found}"



def test_nothing_below_the_cli_imports_it():
    found = {m: sorted(t for t in ts if t == "gmss_ros.cli" or t.startswith("gmss_ros.cli."))
             for m, ts in graph().items() if not (m == "gmss_ros.cli" or m.startswith("gmss_ros.cli."))}
    found = {m: ts for m, ts in found.items() if ts}
    assert not found, f"modules importing the command line: {found}"


def test_package_imports_no_test_bench_or_tools_module():
    dirs = ("test", "bench", "tools")
    outside = set(dirs)
    for d in dirs:
        outside |= {p.stem for p in (ROOT / d).glob("*.py")} | {p.name for p in (ROOT / d).iterdir() if p.is_dir()
                                                                and (p / "__init__.py").exists()}
    found = [f"{m}:{line}: {n}" for m in modules() for n, line in imported_names(m)
             if n.split(".")[0] in outside and not n.startswith("gmss_ros")]
    assert not found, found


def test_no_dunder_import():
    found = [f"{m}:{node.lineno}" for m in modules() for node in ast.walk(tree(m))
             if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "__import__"]
    assert not found, f"__import__ calls (import the module instead): {found}"


def _private_uses() -> dict[str, list[str]]:
    """Module -> the private names (``_x``) of other package modules it uses (``from m import _x``, ``m._x``)."""
    mods = modules()
    out: dict[str, list[str]] = {}

    def private(n: str) -> bool:
        return n.startswith("_") and not n.startswith("__")

    for m in mods:
        aliases = {}  # local name -> package module
        for node in ast.walk(tree(m)):
            if isinstance(node, ast.ImportFrom):
                mod = _from_module(m, node)
                for a in node.names:
                    full = f"{mod}.{a.name}"
                    if full in mods:
                        aliases[a.asname or a.name] = full
                    elif mod.startswith("gmss_ros") and mod != m and private(a.name):
                        out.setdefault(m, []).append(f"from {mod} import {a.name}")
            elif isinstance(node, ast.Import):
                aliases.update({a.asname: a.name for a in node.names if a.asname and a.name in mods})
        for node in ast.walk(tree(m)):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and private(node.attr) and aliases[node.value.id] != m
                    and f"{aliases[node.value.id]}.{node.attr}" not in mods):
                out.setdefault(m, []).append(f"{aliases[node.value.id]}.{node.attr}")
    return out


def test_no_private_name_used_across_modules():
    """What another module uses has a public name (a private *module* of a package is fine for its siblings)."""
    found = {m: sorted(set(v)) for m, v in _private_uses().items()}
    assert not found, found
