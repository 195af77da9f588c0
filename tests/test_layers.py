"""The house's structure: the import contracts of pyproject.toml hold, no import goes round in a
circle, and no module is too long to read."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import grimp

from common.graphs import strongly_connected

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("services", "common")
MAX_LINES = 700


def test_the_import_contracts_in_pyproject_hold():
    # in a child, as `lint-imports` runs: import-linter configures logging, which would silence
    # the loggers of the tests that come after it in this process
    program = ("import sys\nfrom importlinter.cli import lint_imports\n"
               "sys.exit(lint_imports(config_filename='pyproject.toml', no_cache=True, "
               "no_logo=True))")
    run = subprocess.run([sys.executable, "-c", program], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr


def import_cycles(graph: grimp.ImportGraph) -> list[list[str]]:
    """The import cycles of ``graph``: its strongly connected components of two or more
    modules, each sorted."""
    successors = {module: sorted(graph.find_modules_directly_imported_by(module))
                  for module in sorted(graph.modules)}
    return [sorted(c) for c in strongly_connected(successors) if len(c) > 1]


def test_no_import_cycle_anywhere_under_services_and_common():
    graph = grimp.build_graph(*PACKAGES, cache_dir=None)
    cycles = import_cycles(graph)
    assert cycles == [], "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_finder_finds_a_cycle():
    graph = grimp.ImportGraph()
    for module in ("a", "a.one", "a.two", "a.three", "a.four"):
        graph.add_module(module)
    graph.add_import(importer="a.one", imported="a.two")
    graph.add_import(importer="a.two", imported="a.three")
    graph.add_import(importer="a.three", imported="a.one")
    graph.add_import(importer="a.four", imported="a.one")
    assert import_cycles(graph) == [["a.one", "a.three", "a.two"]]


def test_no_module_under_services_or_common_is_over_700_lines():
    long = {str(path.relative_to(ROOT)): lines for package in PACKAGES
            for path in sorted((ROOT / package).rglob("*.py"))
            if (lines := len(path.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert long == {}, f"split these by job (at most {MAX_LINES} lines each): {long}"
