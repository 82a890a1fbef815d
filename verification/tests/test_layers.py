"""The harness in layers (harness unit).

Its folders are its floors, bottom up: analysis/ (pure: readers, error measures, Richardson, dispersion;
no solver runs), runs/ (the methods registry, the runner and its cache, executors, the built-in
scenes), truth/ (exact solutions, stored references), page/ (the report's page); the commands
(cli, compare, convergence, decompose, regress, bench, stability) sit on top. A module imports only from its
own floor and the floors below it, and no module imports, directly or through others, a module that
imports it back, counting imports inside functions too (a function-local import is how a circle
hides)."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]
FLOORS = ("analysis", "runs", "truth", "page")   # bottom up; the top-level modules are the commands


def module_name(p: Path) -> str:
    rel = p.relative_to(PACKAGE.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in PACKAGE.rglob("*.py") if "tests" not in p.relative_to(PACKAGE).parts}


def imports_of(path: Path, known: set[str]) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("verification"):
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                found.add(sub if sub in known else node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("verification.")}
    return {f for f in found if f in known}


def floor(module: str) -> int:
    parts = module.split(".")
    return FLOORS.index(parts[1]) if len(parts) > 2 and parts[1] in FLOORS else len(FLOORS)


def test_every_module_is_on_a_floor_or_a_command():
    top = sorted(m for m in modules() if m.count(".") == 1 and m.split(".")[1] not in FLOORS)
    assert top == ["verification.__main__", "verification.bench", "verification.cli", "verification.compare",
                   "verification.convergence", "verification.decompose", "verification.regress",
                   "verification.stability"], top


def test_a_floor_imports_only_from_itself_and_below():
    mods = modules()
    known = set(mods)
    bad = [f"{m} (floor {FLOORS[floor(m)] if floor(m) < len(FLOORS) else 'commands'}) imports {d}"
           for m, p in mods.items() for d in imports_of(p, known)
           if d not in ("verification",) and not d.endswith("__init__") and floor(d) > floor(m)]
    assert not bad, bad


def test_no_import_circle():
    mods = modules()
    known = set(mods)
    graph = {m: {d for d in imports_of(p, known) if d != m and d.count(".") >= 1} for m, p in mods.items()}
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for d in sorted(graph[m]):
            if d not in graph:
                continue
            if state.get(d) == 1:
                raise AssertionError("import circle: " + " -> ".join(stack[stack.index(d):] + [d]))
            if d not in state:
                visit(d, stack + [d])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
