"""The import layers stay acyclic: a module imports only from its own layer or below.

errors, kernels <- registry, config <- comm, metrics <- tasks, configure <- simulate, render <-
campaign, testing <- analysis <- the command line. Imports inside functions count too (a lazy import is still a dependency).
"""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "swarmcomm"

#: Module (dotted, below swarmcomm) or package prefix -> layer; the longest prefix wins.
LAYERS = {
    "errors": 0, "kernels": 0, "files": 0, "provenance": 0, "bounds": 0, "kernel_cache": 0,
    "registry": 1, "config": 1, "world": 1, "glyphs": 1,
    "comm": 2, "metrics": 2,
    "tasks": 3, "configure": 3,
    "simulate": 4, "stepper": 4, "render": 4, "trajectory": 4, "drawing": 4, "legend": 4,
    "figure_tasks": 4, "figure_models": 4,
    "campaign": 5, "testing": 5, "bench": 5, "env": 5,
    "analysis": 6, "analysis.series": 6, "view": 6,
    "reproduce": 7, "cli": 7, "cli_args": 7, "cli_network": 7, "cli_robustness": 7,
    "cli_view": 7, "__main__": 7,
    "campaign.cli": 7, "analysis.cli": 7,
}

#: Upward imports tolerated (none): (importing top-level module, imported top-level module).
KNOWN: set[tuple[str, str]] = set()


def layer(module: str) -> int:
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        key = ".".join(parts[:k])
        if key in LAYERS:
            return LAYERS[key]
    raise AssertionError(f"swarmcomm.{module} has no layer in tests/test_layers.py")


def imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            if name.startswith("swarmcomm.") and name != "swarmcomm.__version__":
                out.add(name.removeprefix("swarmcomm."))
    return out


def test_imports_respect_the_layers():
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).with_suffix("")
        module = ".".join(p for p in rel.parts if p != "__init__")
        if not module:
            continue  # the package itself re-exports lazily for users
        own = layer(module)
        for target in imports(path):
            top = target.split(".")[0]
            if top not in LAYERS and target.rsplit(".", 1)[0] in LAYERS:
                target = target.rsplit(".", 1)[0]
            try:
                theirs = layer(target)
            except AssertionError:
                theirs = layer(target.rsplit(".", 1)[0])
            pair = (module.split(".")[0], target.split(".")[0])
            if theirs > own and pair not in KNOWN:
                bad.append(f"swarmcomm.{module} (layer {own}) imports swarmcomm.{target} "
                           f"(layer {theirs})")
    assert not bad, "\n".join(bad)
