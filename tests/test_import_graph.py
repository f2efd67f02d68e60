"""The import graph, read from the source with ``ast`` (module- and function-level imports):
no cycle in swarm_env, baselines and agents, and swarm_env's layers import only downwards."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("swarm_env", "baselines", "agents")

#: swarm_env's layers, bottom to top: a module imports only modules of its own layer or lower
SWARM_ENV_LAYERS: tuple[tuple[str, ...], ...] = (
    (
        "validation",
        "overrides",
        "extras",
        "plots",
        "formation_v0",
    ),  # leaves: checks, option parsing, optional deps
    ("geometry",),
    ("formation_quality",),
    ("shapes",),
    ("neighbours",),
    ("forces",),
    ("contacts",),
    ("world",),
    ("contour_field",),
    ("controller",),
    ("budget",),  # the work and memory model, checked before a world is built
    ("membership",),  # who is in the world (robots that fail or join, sizes): scenario options
    ("scenarios",),
    ("bench_scenarios", "swarm_scenario"),
    ("catalogue",),
    ("safety",),
    ("step",),
    ("observations", "rewards", "metrics", "terms"),
    ("core",),
    ("render",),
    ("env", "vector", "safety_wrapper"),
    ("formation_v1",),
)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            out[_module_name(path)] = path
    return out


def _resolve(name: str, known: dict[str, Path]) -> str | None:
    """The known module ``name`` refers to: itself, or its longest known prefix (a name
    imported from a package resolves to the package); None outside our packages."""
    while name:
        if name in known:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(module: str, path: Path, known: dict[str, Path]) -> set[str]:
    """Every module of ours that ``module`` imports anywhere in its source (top level,
    functions, ``TYPE_CHECKING`` blocks)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            names = [f"{prefix}.{a.name}" for a in node.names]
        else:
            continue
        for n in names:
            target = _resolve(n, known)
            if target is not None and target != module:
                out.add(target)
    return out


def _graph() -> dict[str, set[str]]:
    known = _modules()
    return {m: _imports(m, p, known) for m, p in known.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize(
    "package",
    [
        "swarm_env",
        "baselines",
        "agents",
    ],
)
def test_no_import_cycle(package):
    cycles = [c for c in _cycles(_graph()) if any(m.split(".")[0] == package for m in c)]
    assert cycles == [], f"import cycles in {package}: {cycles}"


def test_swarm_env_imports_only_downwards():
    rank = {f"swarm_env.{m}": i for i, layer in enumerate(SWARM_ENV_LAYERS) for m in layer}
    graph = _graph()
    mods = sorted(m for m in graph if m.startswith("swarm_env."))
    assert sorted(set(mods) - set(rank)) == [], "place every swarm_env module in SWARM_ENV_LAYERS"
    upward = [(m, t) for m in mods for t in sorted(graph[m]) if t in rank and rank[t] > rank[m]]
    assert upward == [], f"imports from a lower layer up to a higher one: {upward}"
    # swarm_env never imports baselines or agents
    assert not [(m, t) for m in mods for t in graph[m] if t.split(".")[0] != "swarm_env"]


BACKENDS = ("agents.sb3", "agents.torchrl", "agents.rllib")


def _package_of(module: str, packages: tuple[str, ...]) -> str | None:
    return next((p for p in packages if module == p or module.startswith(p + ".")), None)


def test_the_run_layer_imports_no_backend():
    """agents.runs (the arguments, folders, checkpoints, trust, resolve) names backends through
    ``agents.runs.backend.BACKEND_MODULES`` and imports none, inside functions included."""
    graph = _graph()
    wrong = [(m, t) for m in sorted(graph) if m.startswith("agents.runs") for t in sorted(graph[m])
             if _package_of(t, (*BACKENDS, "agents.bench"))]  # fmt: skip
    assert wrong == [], f"the run layer imports a backend: {wrong}"


def test_no_backend_imports_another():
    """A backend uses the run layer's neutral helpers (``agents.runs.trust``), never another
    backend's modules."""
    graph = _graph()
    wrong = []
    for m in sorted(graph):
        own = _package_of(m, BACKENDS)
        if own is None:
            continue
        wrong += [(m, t) for t in sorted(graph[m]) if _package_of(t, BACKENDS) not in (None, own)]
    assert wrong == [], f"a backend imports another: {wrong}"
