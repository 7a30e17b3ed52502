"""The dependency rule, checked on the AST of every module (docs/architecture.md, "The dependency rule").

* The core (``modcore/``) imports nothing of the plugins (``modcore_plugins``, at module level or
  inside a function) and no solver package at module level; a solver imported inside a function of
  the core must be in :data:`CORE_SOLVER_EXCEPTIONS`, named and with its reason.
* A plugin module (``plugins/modcore_plugins/`` and the example package) imports only the core's
  public API: no ``_private`` name or module of the core, no name left out of a core module's
  ``__all__``, not the global ``default_registry`` (a plugin that composes others is handed the
  Planner's registry), and no module of another plugin.  The modules of one plugin (a subpackage
  such as ``backends/scip/``, or the example distribution) may import each other.  Every module
  under ``plugins/modcore_plugins/`` belongs to a plugin (an entry point of ``pyproject.toml``),
  except the kind folders' ``__init__.py``.

Nothing is imported: the modules are read with :mod:`ast`, so the test runs without any solver.
"""

from __future__ import annotations

import ast
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "modcore"
PLUGINS = ROOT / "plugins"
EXAMPLES = ROOT / "examples"

SOLVERS = frozenset({"pyscipopt", "ortools", "cvxpy", "qpsolvers", "clarabel", "osqp", "highspy", "gurobipy", "cplex"})
"""Top-level packages of the solvers; each belongs to a plugin, never to the core."""

CORE_SOLVER_EXCEPTIONS: dict[tuple[str, str], str] = {
    ("modcore/testing/enumeration.py", "clarabel"): (
        "the conformance suite's independent reference optimum: enumerate_optimum solves the convex QP "
        "of each side choice with clarabel directly, so a reference never depends on a plugin under "
        "test; imported inside the function, so `import modcore` needs no solver"
    ),
}
"""(core file, solver) pairs allowed to import that solver inside a function, each with its reason."""

KNOWN_VIOLATIONS: dict[tuple[str, str, str], str] = {
    # Violations that exist today and are being removed, each as (file, rule, imported module or
    # name): "reason it is still there".  The test fails when a listed one no longer occurs, so the
    # list only shrinks: delete an entry's line when its fix lands.  Empty now: the last ones (issue
    # 13 item 3, composition through the Planner) were lazy importing bigm and bigm_tight and calling
    # default_registry, cpsat calling default_registry for its polish backend, and capped importing
    # uniform's solve_uniform; each now takes them from the registry it is bound to.
}
"""Violations of the rule that exist today and are being removed (see the comment inside)."""


@dataclass(frozen=True)
class Import:
    """One imported module (and name, for ``from m import name``), where, and whether inside a function."""

    line: int
    module: str
    name: str | None
    in_function: bool


@dataclass(frozen=True)
class Violation:
    """One breach of the rule: file, line, rule and what was imported."""

    file: str
    line: int
    rule: str
    target: str
    what: str

    @property
    def key(self) -> tuple[str, str, str]:
        """The line-free identity used by :data:`KNOWN_VIOLATIONS`."""
        return (self.file, self.rule, self.target)

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: [{self.rule}] {self.what}"


def module_name(path: Path, source_root: Path) -> str:
    """Dotted module name of ``path`` below ``source_root`` (a package's ``__init__`` is the package)."""
    parts = list(path.relative_to(source_root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path, source_root: Path) -> list[Import]:
    """Every import statement of ``path``, relative ones resolved against its package."""
    tree = ast.parse(path.read_text(), filename=str(path))
    name = module_name(path, source_root)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: list[Import] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inside = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                found.extend(Import(child.lineno, alias.name, None, in_function) for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package[: len(package) - child.level + 1]
                    module = ".".join(base + ([child.module] if child.module else []))
                else:
                    module = child.module or ""
                found.extend(Import(child.lineno, module, alias.name, in_function) for alias in child.names)
            visit(child, inside)

    visit(tree, False)
    return found


def relative(path: Path) -> str:
    """``path`` relative to the repository, with forward slashes."""
    return path.relative_to(ROOT).as_posix()


def core_files() -> list[Path]:
    """Every module of the core."""
    return sorted(CORE.rglob("*.py"))


def plugin_roots() -> list[tuple[Path, set[str]]]:
    """Each plugin source root with its plugins (the module every import must stay inside)."""
    built_in = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]["modcore"]
    roots = [(PLUGINS, set(built_in.values()))]
    for project in sorted(EXAMPLES.glob("*/pyproject.toml")):
        points = tomllib.loads(project.read_text()).get("project", {}).get("entry-points", {}).get("modcore", {})
        # A third party's distribution is one plugin: its top-level package.
        roots.append((project.parent / "src", {str(value).split(".")[0] for value in points.values()}))
    return roots


def unit_of(module: str, units: set[str]) -> str | None:
    """The plugin ``module`` belongs to (the longest entry-point module it is or lies inside), or None."""
    owners = [unit for unit in units if module == unit or module.startswith(unit + ".")]
    return max(owners, key=len) if owners else None


def core_public_names() -> dict[str, set[str] | None]:
    """For every core module, its ``__all__`` (None when it has none)."""
    public: dict[str, set[str] | None] = {}
    for path in core_files():
        names: set[str] | None = None
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in node.targets):
                names = {elt.value for elt in getattr(node.value, "elts", []) if isinstance(elt, ast.Constant)}
        public[module_name(path, ROOT)] = names
    return public


def is_private(part: str) -> bool:
    """A ``_name`` (dunders such as ``__future__`` or ``__version__`` are not private)."""
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def core_violations() -> list[Violation]:
    """Breaches of the core's half of the rule."""
    found = []
    for path in core_files():
        file = relative(path)
        for imp in imports_of(path, ROOT):
            top = imp.module.split(".")[0]
            if top == "modcore_plugins":
                where = "inside a function" if imp.in_function else "at module level"
                found.append(Violation(file, imp.line, "core-imports-plugin", imp.module,
                                       f"the core imports {imp.module} {where}; the core imports nothing of plugins/"))
            elif top in SOLVERS and not imp.in_function:
                found.append(Violation(file, imp.line, "core-imports-solver", top,
                                       f"the core imports the solver {imp.module} at module level"))
            elif top in SOLVERS and (file, top) not in CORE_SOLVER_EXCEPTIONS:
                found.append(Violation(file, imp.line, "core-imports-solver", top,
                                       f"the core imports the solver {imp.module} inside a function, and "
                                       f"({file!r}, {top!r}) is not in CORE_SOLVER_EXCEPTIONS"))
    return found


def plugin_violations() -> list[Violation]:
    """Breaches of the plugins' half of the rule."""
    public = core_public_names()
    found = []
    for source_root, units in plugin_roots():
        for path in sorted(source_root.rglob("*.py")):
            file = relative(path)
            own = unit_of(module_name(path, source_root), units)
            if own is None and path.name != "__init__.py" and source_root == PLUGINS:
                found.append(Violation(file, 1, "module-outside-plugin", module_name(path, source_root),
                                       "a module under plugins/modcore_plugins/ that is no plugin's (no entry point "
                                       "is it or its package); make it a plugin, part of one, or core API"))
            for imp in imports_of(path, source_root):
                found.extend(_plugin_import_violations(file, imp, own, units, public))
    return found


def _plugin_import_violations(file: str, imp: Import, own: str | None, units: set[str],
                              public: dict[str, set[str] | None]) -> list[Violation]:
    """What is wrong with one import of a plugin module."""
    found = []
    targets = [imp.module] if imp.name is None else [imp.module, f"{imp.module}.{imp.name}"]
    top = imp.module.split(".")[0]
    if top == "modcore":
        full = imp.module if imp.name is None else f"{imp.module}.{imp.name}"
        private = [part for part in full.split(".") if is_private(part)]
        listed = public.get(imp.module)
        if private:
            found.append(Violation(file, imp.line, "plugin-imports-private", full,
                                   f"imports {full}: {private[0]!r} is private to the core; use its public API"))
        elif imp.name == "default_registry" and imp.module.startswith("modcore.plugin"):
            found.append(Violation(file, imp.line, "plugin-uses-global-registry", full,
                                   f"imports {full}: a plugin that composes others uses the registry it is handed "
                                   "(the Planner's), never the global one"))
        elif (imp.name is not None and listed is not None and imp.name not in listed and imp.name != "*"
              and f"{imp.module}.{imp.name}" not in public):
            found.append(Violation(file, imp.line, "plugin-imports-unlisted", full,
                                   f"imports {full}, which {imp.module}.__all__ does not list (not public API)"))
    for target in targets:
        unit = unit_of(target, units)
        if unit is not None and unit != own:
            found.append(Violation(file, imp.line, "plugin-imports-plugin", target,
                                   f"imports {target}, a module of the plugin {unit}; compose through the "
                                   "registry the plugin is handed, or move shared code into the core's public API"))
            break
    if top == "modcore_plugins" and not any(unit_of(t, units) for t in targets) and own is not None:
        found.append(Violation(file, imp.line, "plugin-imports-plugin", imp.module,
                               f"imports {imp.module}, which is no part of this plugin ({own})"))
    return found


def all_violations() -> list[Violation]:
    """Every breach in the tree, core and plugins."""
    return core_violations() + plugin_violations()


def test_dependency_rule_holds() -> None:
    """No breach of the rule beyond the ones listed (with their reason) in KNOWN_VIOLATIONS."""
    found = all_violations()
    for violation in found:
        print(violation, "(known)" if violation.key in KNOWN_VIOLATIONS else "")
    new = [v for v in found if v.key not in KNOWN_VIOLATIONS]
    assert not new, "the dependency rule is broken (docs/architecture.md):\n" + "\n".join(map(str, new))


def test_known_violations_still_exist() -> None:
    """Every KNOWN_VIOLATIONS entry still occurs: a fixed one must leave the list, so the list only shrinks."""
    present = {v.key for v in all_violations()}
    gone = [key for key in KNOWN_VIOLATIONS if key not in present]
    assert not gone, "fixed, delete from KNOWN_VIOLATIONS in tests/test_dependency_rule.py:\n" + "\n".join(
        f"{file}: [{rule}] {target}" for file, rule, target in gone)


def test_core_solver_exceptions_are_used() -> None:
    """Every CORE_SOLVER_EXCEPTIONS entry is a function-level solver import that exists (none stale)."""
    used = {(relative(path), imp.module.split(".")[0]) for path in core_files() for imp in imports_of(path, ROOT)
            if imp.in_function and imp.module.split(".")[0] in SOLVERS}
    stale = [key for key in CORE_SOLVER_EXCEPTIONS if key not in used]
    assert not stale, f"CORE_SOLVER_EXCEPTIONS names imports that no longer exist: {stale}"


def test_the_checker_sees_violations(tmp_path: Path) -> None:
    """The AST reader finds module-level, function-level and relative imports (the test is not vacuous)."""
    package = tmp_path / "pkg" / "sub"
    package.mkdir(parents=True)
    (tmp_path / "pkg" / "__init__.py").write_text("")
    (package / "__init__.py").write_text("from .mod import thing\n")
    (package / "mod.py").write_text(
        "import pyscipopt\nfrom modcore.model import _private\n\ndef f():\n    from ..other import x\n"
    )
    seen = {(i.module, i.name, i.in_function) for i in imports_of(package / "mod.py", tmp_path)}
    assert seen == {("pyscipopt", None, False), ("modcore.model", "_private", False), ("pkg.other", "x", True)}
    assert {(i.module, i.name) for i in imports_of(package / "__init__.py", tmp_path)} == {("pkg.sub.mod", "thing")}
    assert unit_of("modcore_plugins.backends.scip.events", {"modcore_plugins.backends.scip"}) == \
        "modcore_plugins.backends.scip"
    imports = imports_of(CORE / "testing" / "enumeration.py", ROOT)
    assert any(i.module == "clarabel" and i.in_function for i in imports)
