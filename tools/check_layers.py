"""Check that imports only point down the layers and form no cycle.

    python tools/check_layers.py          # prints violations, exits 1 if any

Every ``import`` counts, also those inside functions: a lazy import hides a cycle from
the interpreter, not from the reader. Imports under ``if TYPE_CHECKING:`` (annotations
only, never run) count alike, in the cycle search too: an annotation that names a module
above ties the two for the reader as much as a call does (where a lower module must
name what calls it, it names a protocol below both instead).
Only imports between the project's own packages (``gotpr``, ``assets``, ``pipelines``)
are checked.

Rules
-----
* A module may import modules of its own layer or of a layer below it (:data:`LAYERS`,
  lowest first); an import of a higher layer is an *upward arrow*.
* Inside one layer the module graph must have no cycle (a cycle across layers always
  contains an upward arrow, so it is reported as one).
* :data:`ALLOWED` lists known violations, each with the reason it is still there; an
  allowed entry that no longer occurs is reported too, so the list only shrinks.

The layer of a module is the longest prefix in :data:`LAYERS` that names it or a package
above it; ``gotpr/__init__.py`` is the public facade and sits on top of ``gotpr``.
Standard library only (``ast``), so CI runs it before installing anything.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("gotpr", "assets", "pipelines")

#: Lowest first; modules on one line (a tuple) share a layer.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("gotpr.errors", "gotpr.settings", "gotpr.cancel", "gotpr.cities", "gotpr.numeric",
     "gotpr.threads", "gotpr.spread", "gotpr.subprocs"),
    ("gotpr.store",),
    ("gotpr.osm",),
    ("gotpr.scene",),
    ("gotpr.text",),
    ("gotpr.labels",),
    ("gotpr.model",),
    # Asking back (issue 18): questions from the map over candidate places; the locator
    # asks them, so below it (and below retrieval, which never asks).
    ("gotpr.ask",),
    ("gotpr.retrieval",),
    # Positions (issue 16) reuse the match's slots and relations, so above retrieval.
    ("gotpr.position",),
    # The query front: the Locator and its answers, over retrieval, positions and asking.
    ("gotpr.locate",),
    ("gotpr.evaluate",),
    ("gotpr.report",),
    ("gotpr.serve_limits",),  # request budgets and the head timeout, under the service
    ("gotpr.serve",),
    ("gotpr",),  # the package facade (gotpr/__init__.py)
    # Dagster resources, IO managers, partitions and groups: what the asset stages are
    # given, in assets/ below the stage modules (pipelines/ wires both, above).
    ("assets.resources", "assets.io_manager", "assets.checkpoint_io",
     "assets.partitions", "assets.groups"),
    ("assets",),
    ("pipelines",),
)

#: Known violations ``(importer, imported)``, module names, each with the work that
#: removes it. Listed here so the check passes until that work lands.
ALLOWED: dict[tuple[str, str], str] = {
}


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_modules(root: Path = ROOT, packages: Iterable[str] = PACKAGES) -> dict[str, Path]:
    found = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            found[module_name(path, root)] = path
    return found


def _type_only(tree: ast.AST) -> set[int]:
    """Ids of the import nodes inside ``if TYPE_CHECKING:`` blocks."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else \
                test.attr if isinstance(test, ast.Attribute) else None
            if name == "TYPE_CHECKING":
                out.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return out


def imports_of(name: str, path: Path, known: set[str]) -> tuple[set[str], set[str]]:
    """The project modules ``name`` imports at run time, and those it imports for
    annotations only (``from a import b`` counts ``a.b`` when ``a.b`` is a module,
    else ``a``)."""
    is_package = path.name == "__init__.py"
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    type_only = _type_only(tree)
    out: set[str] = set()
    annotations: set[str] = set()
    for node in ast.walk(tree):
        targets: Iterable[str] = ()
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".")
                anchor = anchor[:len(anchor) - node.level + (1 if is_package else 0)]
                base = ".".join([*anchor, base] if base else anchor)
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base
                       for alias in node.names]
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                (annotations if id(node) in type_only else out).add(target)
    return out, annotations - out


def layer_of(name: str, layers: Sequence[Sequence[str]] = LAYERS) -> int:
    best, rank = -1, -1
    for i, group in enumerate(layers):
        for prefix in group:
            if (name == prefix or name.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), i
    if rank < 0:
        raise SystemExit(f"check_layers: module {name} is in no layer; add it to LAYERS")
    return rank


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    out.append(sorted(component))
    return out


def violations(root: Path = ROOT, packages: Iterable[str] = PACKAGES,
               layers: Sequence[Sequence[str]] = LAYERS,
               allowed: Mapping[tuple[str, str], str] = ALLOWED) -> list[str]:
    """One line per upward arrow, cycle, or stale allow-list entry (none: all is well)."""
    modules = project_modules(root, packages)
    known = set(modules)

    def layer_of_(name: str) -> int:
        return layer_of(name, layers)

    graph, annotations = {}, {}
    for name, path in modules.items():
        graph[name], annotations[name] = imports_of(name, path, known)
    problems, seen = [], set()
    for name in sorted(graph):
        for target in sorted(graph[name] | annotations[name]):
            if layer_of_(target) > layer_of_(name):
                seen.add((name, target))
                if (name, target) not in allowed:
                    problems.append(f"upward import: {name} -> {target}")
    # Cycles among the arrows that are not already reported (or allowed) as upward.
    downward = {n: {t for t in graph[n] | annotations[n] if layer_of_(t) <= layer_of_(n)}
                for n in graph}
    for component in _cycles(downward):
        members = set(component)
        edges = sorted((a, b) for a in component for b in downward[a] if b in members)
        seen.update(edges)
        if not all(edge in allowed for edge in edges):
            problems.append("import cycle: " + ", ".join(f"{a} -> {b}" for a, b in edges))
    problems.extend(f"stale allow-list entry (no longer imported): {a} -> {b}"
                    for a, b in sorted(allowed) if (a, b) not in seen)
    return problems


def main() -> int:
    problems = violations()
    for line in problems:
        print(line)
    if not problems:
        print(f"check_layers: {len(project_modules())} modules, imports point down, no cycles")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
