"""The import graph: arrows point one way (no cycle, function-level imports included), each
stage of the package imports only the stages before it (docs/layout.md: data_gen -> cli -> recipe
-> ... -> sweep), and the entry points kept at the top of the repository only call the package."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIP = {".venv", ".venv-ci", "tests", "notebooks", "benchmarks", "scripts", "data", "results"}


def project_modules() -> dict[str, Path]:
    """Dotted module name -> file, for every project module outside tests and scripts."""
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        if rel.parts[0] in SKIP or rel.parts[0].startswith("."):
            continue
        parts = list(rel.with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imports_of(name: str, path: Path, modules: dict) -> set[str]:
    """Project modules that `name` imports anywhere in its file (module or function level)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            # `from pkg import sub` imports the module pkg.sub; `from mod import name` imports mod
            targets = [
                f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names
            ]
        else:
            continue
        for target in targets:
            while target and target not in modules:  # keras.ops -> not ours; data_gen.io -> ours
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


@pytest.fixture(scope="module")
def graph():
    modules = project_modules()
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def test_the_graph_sees_function_level_imports(graph):
    # the core imports `losses`, `models` and `checkpoint` inside `fit`
    assert {"losses", "models", "checkpoint", "tasks"} <= _short(graph["whiten.core"])
    assert {"core", "recipe", "report", "tasks"} <= _short(graph["whiten.train"])
    assert "whiten.report.sweep" in graph["whiten.report.reproduction"]
    assert graph["whiten"] == {"whiten.api"}  # `from whiten import Identifier`, on first use


def _short(names) -> set:
    """whiten.recipe -> recipe: the package's stages by their own names."""
    return {n.removeprefix("whiten.") for n in names}


def package(graph) -> dict:
    """The package's graph, its modules named without the `whiten.` prefix."""
    inside = {n: deps for n, deps in graph.items() if n.startswith("whiten.")}
    return {n.removeprefix("whiten."): _short(d) for n, d in inside.items()}


ENTRY_POINTS = {"train", "predict", "sweep", "losses", "data_gen", "data_gen.__main__", "models",
                "report", "report.__main__"}  # fmt: skip


def test_the_top_level_files_are_entry_points_into_the_package(graph):
    top = {n for n in graph if n != "whiten" and not n.startswith("whiten.")}
    assert top == ENTRY_POINTS
    for name in top - {"report"}:  # report/ holds the __main__ of `python -m report`
        assert graph[name] and all(d.startswith("whiten.") for d in graph[name]), name
    assert not {d for n, deps in graph.items() if n.startswith("whiten") for d in deps} & top


def find_cycle(graph) -> list | None:
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state:
                cycle = visit(nxt)
                if cycle:
                    return cycle
        state[node] = "done"
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def test_no_import_cycle(graph):
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def closure(graph, name) -> set:
    seen, todo = set(), [name]
    while todo:
        for nxt in graph.get(todo.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


def test_each_stage_imports_only_earlier_stages(graph):
    graph = package(graph)
    assert {m.split(".")[0] for m in closure(graph, "recipe")} <= {"data_gen", "cli"}
    # a run (runspec) is made of the recipe's names; a plan expands into runs; folders name runs
    run_side = {"data_gen", "cli", "recipe", "runspec"}
    assert {m.split(".")[0] for m in closure(graph, "runspec")} <= run_side - {"runspec"}
    # the command's options (by concern) and the command (a plan) sit on the recipe's names
    assert {m.split(".")[0] for m in closure(graph, "options")} <= {"data_gen", "cli", "recipe"}
    plan_side = {"data_gen", "cli", "recipe", "options", "command"}
    assert {m.split(".")[0] for m in closure(graph, "command")} <= plan_side
    assert {m.split(".")[0] for m in closure(graph, "plan")} <= run_side | plan_side
    assert {m.split(".")[0] for m in closure(graph, "run_folders")} <= run_side
    assert not {m for m in closure(graph, "cli") if not m.startswith("data_gen")}
    assert not {m for m in closure(graph, "data_gen") if not m.startswith("data_gen")}
    for lower in ("losses", "ljungbox", "models", "models.timeseries"):  # the math of the loss
        assert not {m for m in closure(graph, lower) if not m.startswith("models")} - {"ljungbox"}
    report_side = closure(graph, "report")
    assert not report_side & {"train", "sweep", "tasks", "evaluate", "checkpoint", "models"}
    # the core fits in memory: the run store (train), the CLI and the API sit on it
    assert not closure(graph, "core") & {"train", "sweep", "predict", "api", "report", "means"}
    # the mean of a model's seeds sits on the core; a run folder is made by run_store alone
    assert not closure(graph, "means") & {"train", "sweep", "predict", "api", "report"}
    assert "core" in graph["means"] and {"run_store", "means"} <= graph["train"]
    assert {m.split(".")[0] for m in closure(graph, "run_store")} <= run_side | {"run_folders"}
    importers = {name for name, deps in graph.items() if "train" in deps}
    assert importers <= {"sweep", "api"}, importers
    assert "sweep" not in {d for deps in graph.values() for d in deps}
    used = {d for name, deps in graph.items() if name not in ("api", "fitted_run") for d in deps}
    assert "predict" not in used  # an entry point, and the API's scoring code
    assert "api" not in {d for deps in graph.values() for d in deps}  # the top: the API
    assert not closure(graph, "predict") & {"train", "sweep", "tasks", "report"}
    # one way to score a trained network of any formulation: training, predict.py and the API
    assert "formulations" in graph["tasks"] and "formulations" in graph["predict"]
    assert not closure(graph, "formulations") & {"tasks", "train", "evaluate", "predict"}
