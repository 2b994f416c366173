"""The house rules, checked: lint, format, docstrings and the shape of the package.

Each rule is one the repository keeps (docs/contributing.md): ``ruff check`` and
``ruff format --check`` clean; every public function documents each of its arguments
in a numpydoc ``Parameters`` section (the check python-control runs on its own API);
no import cycle between the package's modules, and imports only from a module's own floor
or below (the floors of docs/contributing.md); no module over 800 lines; no function
over 80 lines unless its docstring says why (a line starting ``Why long:``); no
``isinstance`` on the control-element classes outside ``workbench/actuators/``; no
``argparse`` and no ``print`` outside ``workbench/cli/``; and no name taken from another package's
private (``_``) namespace.
"""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "workbench"
SOURCES = ["workbench", "tests", "benchmarks", "identification", "data", "designs"]
MAX_MODULE_LINES = 800
MAX_FUNCTION_LINES = 80
ELEMENT_CLASSES = {
    "ControlElement",
    "AlgebraicDamper",
    "BoucWenDamper",
    "MRDamper",
    "MuscleActuator",
    "MusclePair",
    "AdjustableSpring",
    "IdealActuator",
}


def _python_files(*roots: str) -> list[Path]:
    files: list[Path] = []
    for root in roots:
        base = REPO / root
        if base.is_dir():
            files.extend(p for p in base.rglob("*.py") if ".venv" not in p.parts)
    return sorted(files)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _resolve(path: Path, node: ast.ImportFrom) -> str:
    """Absolute module an ``import from`` names."""
    if not node.level:
        return node.module or ""
    base = _module_name(path).split(".")
    if path.name != "__init__.py":
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _ruff(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=False,
    )


def test_ruff_check_is_clean():
    result = _ruff("check", ".")
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_format_is_clean():
    result = _ruff("format", "--check", ".")
    assert result.returncode == 0, result.stdout + result.stderr


def _documented(section: str, name: str) -> bool:
    return re.search(rf"(^|[\s,*]){re.escape(name)}\b[^\n]*(:|$)", section, re.M) is not None


def _parameters_section(doc: str) -> str | None:
    match = re.search(r"Parameters\n-+\n(.*?)(?=\n[A-Z][A-Za-z ]+\n-+\n|\Z)", doc, re.S)
    return match.group(1) if match else None


def _undocumented(fn: ast.FunctionDef | ast.AsyncFunctionDef, doc: str) -> list[str]:
    args = [
        a.arg
        for a in fn.args.posonlyargs + fn.args.args + fn.args.kwonlyargs
        if a.arg not in ("self", "cls")
    ]
    if fn.args.vararg:
        args.append(fn.args.vararg.arg)
    if fn.args.kwarg:
        args.append(fn.args.kwarg.arg)
    if not args:
        return []
    section = _parameters_section(doc)
    if section is None:
        return args
    return [a for a in args if not _documented(section, a)]


def _public_functions(path: Path):
    """(qualified name, function node, docstring) of each public function and method."""
    tree = ast.parse(path.read_text())

    def visit(body, prefix: str, class_doc: str | None):
        for node in body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                yield from visit(node.body, f"{prefix}{node.name}.", ast.get_docstring(node) or "")
            elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                if node.name == "__init__" and class_doc is not None:
                    # numpydoc: the constructor's arguments are documented on the class
                    doc = (ast.get_docstring(node) or "") + "\n\n" + class_doc
                elif node.name.startswith("_"):
                    continue
                else:
                    doc = ast.get_docstring(node) or ""
                if any(
                    isinstance(d, ast.Name)
                    and d.id in ("property", "overload")
                    or isinstance(d, ast.Attribute)
                    and d.attr in ("setter", "overload")
                    for d in node.decorator_list
                ):
                    continue
                yield f"{prefix}{node.name}", node, doc

    yield from visit(tree.body, "", None)


def test_public_functions_document_their_parameters():
    missing = []
    for path in _python_files("workbench"):
        if path.name.startswith("_") and path.name != "__init__.py":
            continue
        for name, node, doc in _public_functions(path):
            absent = _undocumented(node, doc)
            if absent:
                missing.append(f"{path.relative_to(REPO)}:{node.lineno} {name}: {absent}")
    assert not missing, f"{len(missing)} public functions with undocumented arguments:\n" + (
        "\n".join(missing)
    )


def _import_graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in _python_files("workbench")}
    graph: dict[str, set[str]] = defaultdict(set)
    for module, path in files.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                target = _resolve(path, node)
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    graph[module].add(sub if sub in files else target)
            elif isinstance(node, ast.Import):
                graph[module].update(a.name for a in node.names)
        graph[module] = {t for t in graph[module] if t in files and t != module}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def connect(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return found


def test_no_import_cycle():
    graph = _import_graph()
    # a package's __init__ re-exporting its own modules is not a cycle of the design
    for module in list(graph):
        graph[module] = {t for t in graph[module] if not module.startswith(t + ".")}
    assert _cycles(graph) == []


#: The floors of docs/contributing.md ("Module layout"): a module imports from its own
#: floor or below.
FLOORS = {
    1: {
        "errors",
        "outputs",
        "jsonsafe",
        "tomlfile",
        "defaults",
        "limits",
        "ks",
        "provenance",
        "jit",
    },
    2: {"weighting", "excitation", "events", "metrics", "shaping"},
    3: {"body", "plant", "actuators", "identify", "record_input"},
    4: {
        "controller",
        "controller_structure",
        "compensator",
        "sensors",
        "timing",
        "callbacks",
        "closed_loop",
        "stability",
        "evaluation",
    },
    5: {
        "design_space",
        "pareto",
        "limit",
        "verify",
        "constant_input",
        "stationary",
        "lq",
        "lq_sampled",
    },
    6: {
        "studies",
        "robust",
        "robust_front",
        "robust_report",
        "idealisations",
        "sweep",
        "compare",
        "limit_comparison",
        "pipeline",
        "report",
        "plots",
        "export",
    },
    7: {"cli", "__main__"},
}


def _floor(module: str) -> int | None:
    parts = module.split(".")
    if len(parts) == 1:
        return 8  # the package's own __init__ re-exports the API
    return next((f for f, names in FLOORS.items() if parts[1] in names), None)


def test_imports_flow_one_way_by_floor():
    graph = _import_graph()
    unplaced = sorted(m for m in graph if _floor(m) is None)
    assert not unplaced, f"modules with no floor in FLOORS: {unplaced}"
    upward = [
        f"{m} (floor {_floor(m)}) imports {t} (floor {_floor(t)})"
        for m, targets in sorted(graph.items())
        for t in sorted(targets)
        if _floor(t) > _floor(m)
    ]
    assert not upward, "\n".join(upward)


def test_no_module_over_800_lines():
    long = [
        f"{p.relative_to(REPO)}: {n}"
        for p in _python_files("workbench")
        if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    ]
    assert not long, long


def test_no_long_function_without_its_reason():
    long = []
    for path in _python_files("workbench"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = node.end_lineno - node.lineno + 1
                doc = ast.get_docstring(node) or ""
                if length > MAX_FUNCTION_LINES and not re.search(r"^Why long:", doc, re.M):
                    long.append(f"{path.relative_to(REPO)}:{node.lineno} {node.name} ({length})")
    assert not long, "\n".join(long)


def test_no_isinstance_on_element_classes_outside_actuators():
    found = []
    for path in _python_files("workbench"):
        if "actuators" in path.relative_to(PACKAGE).parts[:1]:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in ("isinstance", "issubclass")
                and len(node.args) == 2
            ):
                names = {
                    n.id if isinstance(n, ast.Name) else getattr(n, "attr", "")
                    for n in ast.walk(node.args[1])
                }
                if names & ELEMENT_CLASSES:
                    found.append(f"{path.relative_to(REPO)}:{node.lineno}")
    assert not found, found


def test_no_argparse_outside_cli():
    found = []
    for path in _python_files("workbench"):
        if path.relative_to(PACKAGE).parts[0] == "cli":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            if "argparse" in names:
                found.append(f"{path.relative_to(REPO)}:{node.lineno}")
    assert not found, found


def test_no_printing_outside_cli():
    """Science modules report through return values, logging (stderr) and callbacks."""
    found = [
        f"{path.relative_to(REPO)}:{node.lineno}"
        for path in _python_files("workbench")
        if path.relative_to(PACKAGE).parts[0] != "cli"
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "print"
    ]
    assert not found, found


def _package_of(module: str) -> str:
    return module.rsplit(".", 1)[0] if "." in module else module


def test_no_private_name_taken_from_another_package():
    found = []
    for path in _python_files(*SOURCES):
        here = _module_name(path)
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            target = _resolve(path, node)
            if not target.startswith("workbench"):
                continue
            private_module = any(part.startswith("_") for part in target.split(".")[1:])
            for alias in node.names:
                private = alias.name.startswith("_") and not alias.name.startswith("__")
                if (private or private_module) and not here.startswith(_package_of(target)):
                    found.append(f"{path.relative_to(REPO)}:{node.lineno} {target}.{alias.name}")
    assert not found, found


def test_ruff_is_pinned_in_the_test_extra():
    text = (REPO / "pyproject.toml").read_text()
    assert re.search(r'"ruff==\d+\.\d+\.\d+"', text), "pin ruff in the [test] extra"


def _documents() -> list[Path]:
    return sorted(
        [REPO / "README.md", *(REPO / "docs").glob("*.md"), *(REPO / "data").glob("*/README.md")]
    )


def _resolves(dotted: str) -> bool:
    """Whether ``workbench.a.b.C.d`` names a module or an attribute of one."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for name in parts[i:]:
            if not hasattr(obj, name):
                return False
            obj = getattr(obj, name)
        return True
    return False


def test_the_documents_name_files_and_names_that_exist():
    stale = []
    for doc in _documents():
        text = doc.read_text()
        for path in set(re.findall(r"`((?:workbench|tests|benchmarks)/[\w/]+\.py)`", text)):
            if not (REPO / path).is_file():
                stale.append(f"{doc.relative_to(REPO)}: {path}")
        for name in set(re.findall(r"`(workbench(?:\.\w+)+)", text)):
            if not _resolves(name):
                stale.append(f"{doc.relative_to(REPO)}: {name}")
    assert not stale, "\n".join(sorted(stale))
