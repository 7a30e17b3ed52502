"""The pip command that installs what a plugin is missing, read from its distribution's extras.

Each solver of modcore is an extra (``modcore[scip]``, ``[cpsat]``, ``[cvxpy]``,
``[qp]``, ``[all]``: ``pyproject.toml``).  A plugin declares the modules it needs
(``requires_modules``); when some are not installed, :func:`install_command`
finds the distribution that ships the plugin's package and, among its extras,
the smallest one that requires every missing module (an extra that names
another extra of the same distribution, ``modcore[qp]``, counts its
requirements too): ``pip install "modcore[cpsat]"``.  A third-party plugin's
extras are read the same way.  Without a fitting extra the modules themselves
are named (``pip install NAME``), on the assumption that a module and its
distribution share the name, as every solver here does.

Nothing is imported or downloaded: only installed metadata is read
(:mod:`importlib.metadata`).

Public names: :func:`install_command`, :func:`distribution_extras`.
"""

from __future__ import annotations

import functools
import importlib.metadata
import re

__all__ = ["distribution_extras", "install_command"]

_REQUIREMENT = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(?:\[([^\]]*)\])?")
_EXTRA_MARKER = re.compile(r"""extra\s*==\s*["']([^"']+)["']""")


def install_command(cls: type, missing: list[str]) -> str:
    """The pip command that installs the modules ``missing`` for the plugin class ``cls``.

    Parameters
    ----------
    cls
        A plugin class; its top-level package names the distribution whose extras are read.
    missing
        Modules the class needs (``requires_modules``) that are not installed.

    Returns
    -------
    str
        ``pip install "DIST[EXTRA]"`` for the smallest extra of the plugin's distribution that
        requires every missing module, else ``pip install MODULE ...``.
    """
    distribution = _distribution_of(cls.__module__.split(".", 1)[0])
    if distribution is not None:
        extras = distribution_extras(distribution)
        wanted = {_normal(m) for m in missing}
        fitting = [extra for extra, names in extras.items() if wanted <= names]
        if fitting:
            best = min(fitting, key=lambda extra: (len(extras[extra]), extra))
            return f'pip install "{distribution}[{best}]"'
    return "pip install " + " ".join(missing)


def distribution_extras(distribution: str) -> dict[str, frozenset[str]]:
    """Each extra of an installed distribution and the (normalised) names of all it requires.

    Parameters
    ----------
    distribution
        The name of an installed distribution, e.g. ``modcore``.

    Returns
    -------
    dict of str to frozenset of str
        Extra -> requirement names, an extra of the same distribution expanded into its own
        (``all = ["modcore[scip,qp]"]`` gives every name of ``scip`` and ``qp``); empty when the
        distribution is not installed.
    """
    return dict(_extras(_normal(distribution)))


@functools.lru_cache(maxsize=None)
def _extras(distribution: str) -> tuple[tuple[str, frozenset[str]], ...]:
    """:func:`distribution_extras`, cached (metadata does not change while the process runs)."""
    try:
        requires = importlib.metadata.distribution(distribution).requires or []
    except importlib.metadata.PackageNotFoundError:
        return ()
    direct: dict[str, set[str]] = {}
    nested: dict[str, set[str]] = {}
    for requirement in requires:
        marker, name = _EXTRA_MARKER.search(requirement), _REQUIREMENT.match(requirement)
        if marker is None or name is None:
            continue
        extra = marker.group(1)
        if _normal(name.group(1)) == distribution:  # "modcore[qp]": the extras of this distribution
            nested.setdefault(extra, set()).update(e.strip() for e in (name.group(2) or "").split(",") if e.strip())
        else:
            direct.setdefault(extra, set()).add(_normal(name.group(1)))
    return tuple((extra, frozenset(_expand(extra, direct, nested, set()))) for extra in sorted(direct.keys() | nested.keys()))


def _expand(extra: str, direct: dict[str, set[str]], nested: dict[str, set[str]], seen: set[str]) -> set[str]:
    """The requirement names of ``extra``, with those of the extras it names (each once)."""
    seen.add(extra)
    names = set(direct.get(extra, ()))
    for inner in nested.get(extra, ()):
        if inner not in seen:
            names |= _expand(inner, direct, nested, seen)
    return names


@functools.lru_cache(maxsize=None)
def _distribution_of(package: str) -> str | None:
    """The installed distribution that ships the top-level package ``package``; None when none does."""
    found = importlib.metadata.packages_distributions().get(package) or []
    return found[0] if found else None


def _normal(name: str) -> str:
    """A distribution name as pip compares them: lower case, runs of ``-_.`` as ``-``."""
    return re.sub(r"[-_.]+", "-", name).lower()
