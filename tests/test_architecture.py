"""The layout's rules, checked on the source: layers, no cycles, no CLI words in the library."""

from __future__ import annotations

import ast
from pathlib import Path

import motionbase

PACKAGE = Path(motionbase.__file__).parent

#: Layers from the bottom; a module may import its own layer or any layer below.
LAYERS = (
    (
        "foundation",
        (
            "errors",
            "presets",
            "rotations",
            "motion",
            "body",
            "io",
            "friction",
            "report.content",
            "report.figures",
            "report.assets",
        ),
    ),
    ("platform", ("platform", "report.tables", "report.scene")),
    ("subsystems", ("vehicle", "cueing", "hydraulic", "rotary", "live")),
    ("descriptions", ("rigs",)),
    ("studies", ("sweep",)),
    ("top", ("report", "experiments", "cli")),
)


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(("motionbase", *parts))] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """motionbase modules imported anywhere in the file, inside functions included."""
    found = set()
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = {  # imports under `if TYPE_CHECKING:` never run
        id(sub)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for stmt in node.body
        for sub in ast.walk(stmt)
    }
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            assert node.level == 0, f"{name}: relative import of {node.module}"
            # `from pkg import submodule` depends on the submodule (pkg's __init__ is a docstring or re-exports).
            targets = [
                f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in MODULES else node.module for a in node.names
            ]
        else:
            continue
        found.update(t for t in targets if t in MODULES and t != name)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(module: str) -> int:
    rel = module.removeprefix("motionbase").lstrip(".")
    best, best_len = None, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (rel == prefix or rel.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = index, len(prefix)
    assert best is not None or rel == "", f"{module} is in no layer"
    return -1 if best is None else best


def test_no_import_cycles():
    visiting, done, cycles = set(), set(), []

    def visit(node, stack):
        visiting.add(node)
        stack.append(node)
        for nxt in sorted(GRAPH[node]):
            if nxt in visiting:
                cycles.append(stack[stack.index(nxt) :] + [nxt])
            elif nxt not in done:
                visit(nxt, stack)
        stack.pop()
        visiting.discard(node)
        done.add(node)

    for node in sorted(GRAPH):
        if node not in done:
            visit(node, [])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_imports_point_down_the_layers():
    upward = [
        f"{a} ({LAYERS[_layer(a)][0]}) imports {b} ({LAYERS[_layer(b)][0]})"
        for a, targets in GRAPH.items()
        for b in targets
        if b != "motionbase" and _layer(b) > _layer(a)
    ]
    assert not upward, "\n".join(upward)


def test_at_most_eight_loose_modules():
    loose = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__")
    assert len(loose) <= 8, loose


def test_no_flag_words_outside_the_cli():
    """Library messages name Python parameters; only the CLI speaks in flags."""
    offenders = []
    for name, path in MODULES.items():
        if name == "motionbase.cli" or name.startswith("motionbase.cli."):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Raise) and node.exc is not None:
                for sub in ast.walk(node.exc):
                    if isinstance(sub, ast.Constant) and isinstance(sub.value, str) and "--" in sub.value:
                        offenders.append(f"{name}:{sub.lineno}: {sub.value!r}")
    assert not offenders, "\n".join(offenders)


def test_every_public_function_is_annotated():
    """Module-level public functions and public classes' methods: every parameter and the return."""
    missing = []
    for name, path in MODULES.items():
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.FunctionDef):
                functions = [node]
            elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                functions = [f for f in node.body if isinstance(f, ast.FunctionDef)]
            else:
                continue
            for f in functions:
                if f.name.startswith("_") and f.name != "__init__":
                    continue
                args = [a for a in f.args.posonlyargs + f.args.args + f.args.kwonlyargs if a.arg not in ("self", "cls")]
                args += [a for a in (f.args.vararg, f.args.kwarg) if a is not None]
                if any(a.annotation is None for a in args) or (f.returns is None and f.name != "__init__"):
                    missing.append(f"{name}.{f.name} (line {f.lineno})")
    assert not missing, "not annotated:\n" + "\n".join(missing)
