"""Architecture gates: the layers as folders, imports only downwards, no import cycle anywhere in ``nrftc/``.

The layers are those of ``docs/architecture.md`` (bottom first), each a set of folders (subpackages of
``nrftc``); only :data:`TOP_LEVEL` modules sit directly in ``nrftc/``. A module may import from its own layer or
any lower one, never from a higher one. Every import counts: inside functions (a lazy import is still a
dependency) and under ``if TYPE_CHECKING:`` (a cycle of annotations is still a cycle). Also: no private
(``_name``) module or name imported from outside the package that owns it, no module assigns to another module's
attributes (no monkeypatching), no import cycle inside a package (a package's ``__init__`` counts), no module
over 600 lines, no function over 100 lines, and every name of every ``__all__`` resolves. An exception is listed
here with its reason.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "nrftc"

#: (layer name, folders), bottom first: every module lives in one of these subpackages (or is one of TOP_LEVEL);
#: a folder imports only from its own layer or lower ones
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("core", ("nrftc.core",)),
    ("model", ("nrftc.model",)),
    ("control", ("nrftc.control",)),
    ("simulation", ("nrftc.simulation",)),
    ("outputs", ("nrftc.output", "nrftc.playback")),
    ("experiment", ("nrftc.experiment",)),
    ("runs", ("nrftc.sweep", "nrftc.tune", "nrftc.hw")),
    ("interface", ("nrftc.cli", "nrftc.__main__", "nrftc")),
)

#: the only modules directly under nrftc/, with the reason each is there
TOP_LEVEL = {
    "nrftc": "the public face: the library API's names, imported lazily from the subpackages",
    "nrftc.__main__": "python -m nrftc",
    "nrftc.cli": "the nrftc command: parsers and dispatch, the handlers loaded from the subpackages",
}

#: modules LAYERS names before they exist, with the reason
PLANNED: dict[str, str] = {}

#: ``module.attribute`` assignments to another module that are allowed, with the reason
MODULE_WRITES = {
    ("nrftc.core.exceptions", "sys.unraisablehook"): "the interpreter's documented hook, restored when the block ends",
    ("nrftc.cli", "sys.stdout"): "the interpreter's standard stream, guarded against a closed pipe while a command "
    "runs and restored after it",
}

#: functions over MAX_FUNCTION_LINES lines that are allowed for now, with the reason
LONG_FUNCTIONS = {}
#: packages whose import cycle is allowed for now, with the reason
CYCLES: dict[str, str] = {}
MAX_FUNCTION_LINES = 100


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def layer_of(module: str) -> int:
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if p == "nrftc":
                if module == "nrftc":
                    return i
            elif module == p or module.startswith(p + "."):
                return i
    raise AssertionError(f"{module} is in no layer: add it to LAYERS here and to docs/architecture.md")


def _type_checking_lines(tree: ast.AST) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for sub in node.body:
                for n in ast.walk(sub):
                    if hasattr(n, "lineno"):
                        lines.add(n.lineno)
    return lines


def imports_of(path: Path, types: bool = True) -> set[str]:
    """The ``nrftc`` modules that the file at ``path`` imports (resolved to module names); with ``types``, those
    under ``if TYPE_CHECKING:`` too (a cycle of annotations is still a cycle between two designs)."""
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    tree = ast.parse(path.read_text(), str(path))
    skip = set() if types else _type_checking_lines(tree)
    known = all_modules()
    out: set[str] = set()
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skip:
            continue
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                root = ".".join(base + ([node.module] if node.module else []))
            else:
                root = node.module or ""
            # `from pkg import sub` depends on pkg.sub when that is a module, else on pkg itself
            names = [f"{root}.{a.name}" if f"{root}.{a.name}" in known else root for a in node.names]
        else:
            continue
        for name in names:
            if name.split(".")[0] != "nrftc":
                continue
            # the longest known module that the name starts with
            while name and name not in known:
                name = name.rpartition(".")[0]
            if name and name != mod:
                out.add(name)
    return out


_MODULES: dict[str, Path] = {}


def all_modules() -> dict[str, Path]:
    if not _MODULES:
        for path in sorted(PKG.rglob("*.py")):
            _MODULES[module_name(path)] = path
    return _MODULES


def graph() -> dict[str, set[str]]:
    return {m: imports_of(p) for m, p in all_modules().items()}


def _is_package_init(module: str) -> bool:
    return all_modules()[module].name == "__init__.py"


def upward_imports(g: dict[str, set[str]]) -> list[str]:
    """Every import in ``g`` that runs against the layer order."""
    bad = []
    for mod, deps in g.items():
        lm = layer_of(mod)
        for dep in deps:
            if layer_of(dep) > lm:
                bad.append(f"{mod} ({LAYERS[lm][0]}) imports {dep} ({LAYERS[layer_of(dep)][0]})")
    return sorted(bad)


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``g`` as a list of modules (first == last), or None."""
    color: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        color[n] = 1
        stack.append(n)
        for d in sorted(g.get(n, ())):
            if color.get(d) == 1:
                return [*stack[stack.index(d) :], d]
            if color.get(d) is None and (found := visit(d)):
                return found
        stack.pop()
        color[n] = 2
        return None

    for n in sorted(g):
        if color.get(n) is None and (found := visit(n)):
            return found
    return None


def test_every_module_is_in_a_layer():
    for m in all_modules():
        layer_of(m)


def test_only_the_public_face_at_the_top_level():
    modules = all_modules()
    top = {m for m in modules if m == "nrftc" or (m.count(".") == 1 and not _is_package_init(m))}
    assert not top - set(TOP_LEVEL), (
        f"modules at nrftc/'s top level (move them into a layer's folder): {sorted(top - set(TOP_LEVEL))}"
    )
    folders = {p for _, prefixes in LAYERS for p in prefixes}
    packages = {m for m in modules if m.count(".") == 1 and _is_package_init(m)}
    assert not packages - folders, f"packages in no layer: {sorted(packages - folders)}"


def _owner(module: str) -> str:
    """The package a private module or name belongs to: ``nrftc.a._b`` -> ``nrftc.a``."""
    return module.rpartition(".")[0]


def private_imports(path: Path) -> list[str]:
    """Imports in the file at ``path`` of a private (``_name``) module or name from outside the package owning it."""
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    known = all_modules()
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            pairs = [(a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                root = ".".join(base[: len(base) - (node.level - 1)] + ([node.module] if node.module else []))
            else:
                root = node.module or ""
            pairs = [(f"{root}.{a.name}", None) if f"{root}.{a.name}" in known else (root, a.name) for a in node.names]
        else:
            continue
        for target, name in pairs:
            if target.split(".")[0] != "nrftc":
                continue
            parts = target.split(".")
            for i, part in enumerate(parts[1:], start=1):
                if part.startswith("_") and not part.startswith("__"):
                    owner = ".".join(parts[:i])
                    if not (mod == owner or mod.startswith(owner + ".")):
                        out.append(f"{mod} imports {target}")
                    break
            if name and name.startswith("_") and not name.startswith("__"):
                owner = target if _is_package_init(target) else _owner(target)
                if not (mod == owner or mod.startswith(owner + ".")):
                    out.append(f"{mod} imports {target}.{name}")
    return out


def test_no_private_import_across_packages():
    bad = sorted(x for p in all_modules().values() for x in private_imports(p))
    assert not bad, "private names used outside their package (make them public or move the user in):\n" + "\n".join(
        bad
    )


def test_imports_run_only_downwards():
    bad = upward_imports(graph())
    assert not bad, "imports against the layer order:\n" + "\n".join(bad)


def test_no_import_cycle():
    # a package's __init__ importing its own submodules is the registry pattern; edges from a submodule
    # back to its own package's __init__ are dropped, so a reported cycle involves two real modules
    g = {
        mod: {d for d in deps if not (_is_package_init(d) and mod.startswith(d + "."))} for mod, deps in graph().items()
    }
    cycle = find_cycle(g)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_no_module_over_600_lines():
    long = {m: n for m, p in all_modules().items() if (n := len(p.read_text().splitlines())) > 600}
    assert not long, f"modules over 600 lines: {long}"


def test_every_layer_entry_names_a_module():
    known = set(all_modules())
    stale = [
        p
        for _, prefixes in LAYERS
        for p in prefixes
        if p not in PLANNED and not any(m == p or m.startswith(p + ".") for m in known)
    ]
    assert not stale, f"LAYERS names modules that do not exist: {stale}"
    assert not [p for p in PLANNED if p in known], "a PLANNED module exists now: drop it from PLANNED"


def module_writes(source: str, module: str) -> list[str]:
    """``name.attr = ...`` (and ``setattr(name, ...)``) in ``source`` where ``name`` is an imported module."""
    tree = ast.parse(source)
    package = module.rpartition(".")[0] if not module.endswith("__init__") else module
    known = all_modules()
    modules: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules.update(a.asname or a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - (node.level - 1)] if node.level else []
            root = ".".join(base + ([node.module] if node.module else []))
            modules.update(a.asname or a.name for a in node.names if f"{root}.{a.name}" in known)
    out = []
    for node in ast.walk(tree):
        targets: list[ast.expr] = []
        if isinstance(node, ast.Assign):
            targets = list(node.targets)
        elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
            targets = [node.target]
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("setattr", "delattr")
            and node.args
            and isinstance(node.args[0], ast.Name)
            and node.args[0].id in modules
        ):
            out.append(f"{node.args[0].id}.<{node.func.id}>")
        for target in targets:
            for t in ast.walk(target):
                if isinstance(t, ast.Attribute) and isinstance(t.ctx, ast.Store):
                    base = t.value
                    while isinstance(base, ast.Attribute):
                        base = base.value
                    if isinstance(base, ast.Name) and base.id in modules:
                        out.append(ast.unparse(t))
    return out


def test_no_module_assigns_to_another_modules_attributes():
    bad = [
        f"{m}: {w}"
        for m, p in all_modules().items()
        for w in module_writes(p.read_text(), m)
        if (m, w) not in MODULE_WRITES
    ]
    assert not bad, "monkeypatching in nrftc/ (pass the object down instead):\n" + "\n".join(bad)


#: the modules that may write a text file atomically themselves: the one writer and the manifest it records in
TEXT_WRITERS = {"nrftc.output.rundir", "nrftc.output.manifest", "nrftc.core.io"}


def text_writers(src: str) -> bool:
    """Whether a module's source calls ``atomic_write_text`` (its own text file, past the one writer)."""
    return any(
        isinstance(n, ast.Call) and ast.unparse(n.func).split(".")[-1] == "atomic_write_text"
        for n in ast.walk(ast.parse(src))
    )


def test_one_public_writer_of_text_outputs():
    """run, hw run, sweep, tune and the scorecard write their text files through ``output.rundir.write_text`` (the
    manifest announced first, an OS error one line naming the file), not ``atomic_write_text`` of their own."""
    bad = [m for m, p in all_modules().items() if m not in TEXT_WRITERS and text_writers(p.read_text())]
    assert not bad, "write text outputs with nrftc.output.rundir.write_text:\n" + "\n".join(bad)


def package_cycles(g: dict[str, set[str]], packages: set[str]) -> dict[str, list[str]]:
    """Each package's import cycle among its own modules, its ``__init__`` included (package -> cycle)."""
    out = {}
    for pkg in sorted(packages):
        inside = {
            m: {d for d in deps if d == pkg or d.startswith(pkg + ".")}
            for m, deps in g.items()
            if m.startswith(pkg + ".")
        }
        inside[pkg] = {d for d in g[pkg] if d.startswith(pkg + ".")}
        if pkg != "nrftc" and (cycle := find_cycle(inside)):
            out[pkg] = cycle
    return out


def test_no_import_cycle_inside_a_package():
    g = graph()
    bad = {p: c for p, c in package_cycles(g, {m for m in g if _is_package_init(m)}).items() if p not in CYCLES}
    assert not bad, "import cycles inside a package: " + "; ".join(" -> ".join(c) for c in bad.values())


def long_functions(source: str, module: str, limit: int = MAX_FUNCTION_LINES) -> dict[str, int]:
    """Functions and methods of ``source`` over ``limit`` lines (decorators excluded): qualified name -> lines."""
    out: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}.{child.name}"
                if not isinstance(child, ast.ClassDef) and (n := (child.end_lineno or 0) - child.lineno + 1) > limit:
                    out[name] = n
                visit(child, name)

    visit(ast.parse(source), module)
    return out


def test_no_function_over_100_lines():
    found = {name: n for m, p in all_modules().items() for name, n in long_functions(p.read_text(), m).items()}
    bad = {name: n for name, n in found.items() if name not in LONG_FUNCTIONS}
    assert not bad, f"functions over {MAX_FUNCTION_LINES} lines (split them, or list one in LONG_FUNCTIONS): {bad}"
    assert not [f for f in LONG_FUNCTIONS if f not in found], "a LONG_FUNCTIONS entry is short now: drop it"


def _public_modules() -> list[str]:
    return [m for m, p in all_modules().items() if "__all__" in p.read_text() and m != "nrftc.__main__"]


@pytest.mark.parametrize("module", _public_modules())
def test_every_name_in_all_resolves(module):
    mod = importlib.import_module(module)
    missing = [name for name in mod.__all__ if not hasattr(mod, name)]
    assert not missing, f"{module}.__all__ names what it does not have: {missing}"
    assert len(set(mod.__all__)) == len(mod.__all__), f"{module}.__all__ repeats a name"


def test_the_gates_can_fail():
    fake = {"nrftc.model.robot": {"nrftc.cli"}, "nrftc.cli": {"nrftc.model.robot"}, "nrftc.core.params": set()}
    assert upward_imports(fake) == ["nrftc.model.robot (model) imports nrftc.cli (interface)"]
    assert find_cycle(fake) == ["nrftc.cli", "nrftc.model.robot", "nrftc.cli"]
    assert find_cycle({"nrftc.cli": {"nrftc.model.robot"}, "nrftc.model.robot": set()}) is None
    patch = "from ..model import robot as robot_mod\nimport numpy\n\ndef f():\n    robot_mod.load_models = g\n"
    patch += "    numpy.x.y = 2\n"
    assert module_writes(patch, "nrftc.sweep.worker") == ["robot_mod.load_models", "numpy.x.y"]
    assert module_writes("import os\n\ndef f(self):\n    self.os = os\n", "nrftc.x") == []
    body = "".join(f"        x = {i}\n" for i in range(MAX_FUNCTION_LINES))
    assert long_functions(f"class A:\n    def f(self):\n{body}", "m") == {"m.A.f": MAX_FUNCTION_LINES + 1}
    short = "".join(f"    x = {i}\n" for i in range(MAX_FUNCTION_LINES - 1))
    assert long_functions(f"def g():\n{short}", "m") == {}
    pkg = {"nrftc.k": {"nrftc.k.a"}, "nrftc.k.a": {"nrftc.k"}, "nrftc.k.b": set()}
    assert package_cycles(pkg, {"nrftc.k"}) == {"nrftc.k": ["nrftc.k", "nrftc.k.a", "nrftc.k"]}
    assert package_cycles({"nrftc.k": {"nrftc.k.a"}, "nrftc.k.a": set()}, {"nrftc.k"}) == {}
    assert text_writers("from ..core import io\n\ndef f(p):\n    io.atomic_write_text(p, 'x')\n")
    assert not text_writers("from ..output.rundir import write_text\n\ndef f(p):\n    write_text(p, 'x')\n")
