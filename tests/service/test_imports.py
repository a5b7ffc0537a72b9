"""Import layering inside the service: the API sits on top, the pipeline is imported by name."""

import ast
from pathlib import Path

import opsynth.service
from opsynth.service.jobs import JobSpec, load_pipeline
from opsynth.service.pipeline import run_pipeline

SERVICE = Path(opsynth.service.__file__).resolve().parent
API = SERVICE / "api"

# `opsynth serve` is the command that runs the app: the one module outside api/ that needs it.
RUNS_THE_APP = {("cli/serve.py", "opsynth.service.api.main")}


def parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"))


def imports(tree: ast.AST) -> list[tuple[str, ast.AST]]:
    """(module, node) for every absolute import in ``tree``, top level or nested."""
    out: list[tuple[str, ast.AST]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, node) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, node))
            out += [(f"{node.module}.{alias.name}", node) for alias in node.names]
    return out


def test_nothing_outside_api_imports_the_api() -> None:
    found = set()
    for path in SERVICE.rglob("*.py"):
        if API in path.parents:
            continue
        rel = path.relative_to(SERVICE).as_posix()
        for module, _node in imports(parse(path)):
            # opsynth.service.api itself or one of its modules (not the names imported from it)
            if module.startswith("opsynth.service.api") and module.count(".") in (2, 3):
                found.add((rel, module))
    assert found == RUNS_THE_APP
    assert len(list(SERVICE.rglob("*.py"))) > 10  # the walk saw the package


def test_the_pipeline_never_imports_jobs_at_run_time() -> None:
    tree = parse(SERVICE / "pipeline.py")
    guarded = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING"
        for n in ast.walk(node)
    }
    uses = [n for m, n in imports(tree) if m == "opsynth.service.jobs"]
    assert all(id(n) in guarded for n in uses)
    # what a job runs with comes from the context module, which imports neither
    assert "opsynth.service.context" in {m for m, _ in imports(tree)}
    context = {m for m, _ in imports(parse(SERVICE / "context.py"))}
    assert not context & {"opsynth.service.jobs", "opsynth.service.pipeline"}


def test_the_default_pipeline_is_imported_not_named() -> None:
    spec = JobSpec("p", {}, "sqlite://", "/tmp")
    assert spec.pipeline is None and load_pipeline(spec.pipeline) is run_pipeline
    names = [
        node.value
        for path in SERVICE.rglob("*.py")
        for node in ast.walk(parse(path))
        if isinstance(node, ast.Constant) and isinstance(node.value, str)
    ]
    assert not [n for n in names if n.startswith("opsynth.service.pipeline:")]
