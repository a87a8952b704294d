"""Architecture gates: no import cycle in ``nrftc/``, imports only downwards in the documented layer order.

The layers are those of ``docs/architecture.md`` (bottom first). Every module of the package must be
placed in one; a module may import from its own layer or any lower one, never from a higher one.
Imports inside functions count too (a lazy import is still a dependency), except those under
``if TYPE_CHECKING:``.
"""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "nrftc"

#: (layer name, module prefixes), bottom first; a module belongs to the first layer with a matching prefix
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "foundation",
        ("nrftc.exceptions", "nrftc.params", "nrftc.registry", "nrftc.plugin", "nrftc._io", "nrftc.safe_yaml"),
    ),
    (
        "model",
        (
            "nrftc.meshes",
            "nrftc.description",
            "nrftc.inertia",
            "nrftc.chain",
            "nrftc.locking",
            "nrftc.urdf_loader",
            "nrftc.robot",
            "nrftc.task_dynamics",
            "nrftc.theory",
        ),
    ),
    (
        "plug-ins",
        (
            "nrftc.surfaces",
            "nrftc.robust_terms",
            "nrftc.laws",
            "nrftc.force_compensation",
            "nrftc.trajectories",
            "nrftc.human_forces",
            "nrftc.disturbances",
            "nrftc.signals",
            "nrftc.plant",
        ),
    ),
    (
        "control and simulation",
        (
            "nrftc.controller",
            "nrftc.kernels",
            "nrftc.build",
            "nrftc.core_terms",
            "nrftc.integrators",
            "nrftc.engines",
            "nrftc.recorder",
            "nrftc.simulation",
            "nrftc.log",
            "nrftc.metrics",
            # the real-time loop's pieces (issue 21): no config, no outputs
            "nrftc.hw.interface",
            "nrftc.hw.safety",
            "nrftc.hw.timing",
            "nrftc.hw.wire",
            "nrftc.hw.loop",
            "nrftc.hw.plant_server",
        ),
    ),
    (
        "experiment setup",
        (
            "nrftc.config",
            "nrftc.schema",
            "nrftc.model_error",
            "nrftc.scenario",
            "nrftc.defaults",
            "nrftc.sizing",
            "nrftc.checks",
            "nrftc.manifest",
            "nrftc.inspection",
        ),
    ),
    ("outputs", ("nrftc.plots", "nrftc.report", "nrftc.playback", "nrftc.meshcat_playback")),
    ("runs", ("nrftc.experiment", "nrftc.scorecard", "nrftc.sweep", "nrftc.tune", "nrftc.hw")),
    ("interface", ("nrftc.cli", "nrftc.__main__", "nrftc")),
)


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


def imports_of(path: Path) -> set[str]:
    """The ``nrftc`` modules that the file at ``path`` imports (resolved to module names)."""
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    tree = ast.parse(path.read_text(), str(path))
    skip = _type_checking_lines(tree)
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


def test_the_gates_can_fail():
    fake = {"nrftc.robot": {"nrftc.cli"}, "nrftc.cli": {"nrftc.robot"}, "nrftc.params": set()}
    assert upward_imports(fake) == ["nrftc.robot (model) imports nrftc.cli (interface)"]
    assert find_cycle(fake) == ["nrftc.cli", "nrftc.robot", "nrftc.cli"]
    assert find_cycle({"nrftc.cli": {"nrftc.robot"}, "nrftc.robot": set()}) is None
