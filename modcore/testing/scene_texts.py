"""Small scene files as TOML text for tests and benchmark scripts: one copy of each, each solved in under a second.

The project's tests (``tests/conftest.py``) and the scripts under
``benchmarks/`` write these to a file and run ``modcore`` on it; a plugin
author may use them the same way.

Public API
----------
:data:`EVERY_KEY_SCENE_TOML`, :data:`CORRIDOR_SCENE_TOML`,
:data:`DOUBLE_INTEGRATOR_SCENE_TOML`, :data:`INFEASIBLE_SCENE_TOML`, :func:`renamed`.
"""

from __future__ import annotations

__all__ = ["CORRIDOR_SCENE_TOML", "DOUBLE_INTEGRATOR_SCENE_TOML", "EVERY_KEY_SCENE_TOML", "INFEASIBLE_SCENE_TOML",
           "renamed"]

EVERY_KEY_SCENE_TOML = """\
name = "valid"
horizon = 6
tau = 0.5

[weights]
alpha_r = 0.5
alpha_o = 100.0
alpha_re = 10.0

[robot]
model = "single_integrator"
radius = 0.2
start = [0.0, 0.0]
goal = [2.0, 0.0]
u_max = 1.0

[robot.bounds]
x = [-0.5, 2.5]
y = [-1.0, 1.0]

[[obstacles]]
name = "A"
position = [1.0, 0.0]
radius = 0.2
s_max = 1.0

[[obstacles]]
name = "B"
position = [1.0, 0.8]
radius = 0.1
s_max = 0.0
weight = 2.0
s_bounds = { y = [-0.5, 0.0] }
bounds = { x = [0.5, 1.5], y = [0.0, 1.0] }
"""
"""A scene that uses every key of the spec (section 2): it must load.  T = 6, one movable and one fixed obstacle."""

CORRIDOR_SCENE_TOML = """\
name = "tiny"
horizon = 6
tau = 0.5

[robot]
model = "single_integrator"
radius = 0.2
start = [0.0, 0.0]
goal = [2.5, 0.0]
u_max = 1.0

[robot.bounds]
x = [-0.5, 3.0]
y = [-0.3, 0.3]

[[obstacles]]
name = "A"
position = [1.0, 0.0]
radius = 0.2
s_max = 1.0

[[obstacles]]
name = "B"
position = [2.0, 0.1]
radius = 0.2
s_max = 1.0
"""
"""Two obstacles in a corridor too narrow to pass them: both must move; SCIP proves it in well under a second."""

DOUBLE_INTEGRATOR_SCENE_TOML = """\
name = "double"
horizon = 6
tau = 0.5

[robot]
model = "double_integrator"
radius = 0.2
start = [0.0, 0.0]
goal = [1.5, 0.0]
u_max = 1.0
v_max = 1.0

[robot.bounds]
x = [-0.5, 2.0]
y = [-1.0, 1.0]

[[obstacles]]
name = "A"
position = [0.8, 0.0]
radius = 0.2
s_max = 1.0
"""
"""A double integrator (|a| <= 1, |v| <= 1) passing one obstacle."""

INFEASIBLE_SCENE_TOML = """\
name = "infeasible"
horizon = 4
tau = 0.5

[robot]
model = "double_integrator"
radius = 0.1
start = [0.0, 0.0]
start_state = [0.0, 0.0, 2.0, 0.0]
goal = [3.0, 0.0]
u_max = 0.1

[[obstacles]]
name = "wall"
position = [1.0, 0.0]
radius = 0.3
s_max = 0.0
"""
"""No trajectory exists: a double integrator at 2 m/s with at most 0.1 m/s^2 of braking reaches a fixed
obstacle's square at step 2 whatever it does."""


def renamed(text: str, name: str) -> str:
    """The scene ``text`` with its top-level ``name`` set to ``name`` (the first line of each text above).

    Parameters
    ----------
    text
        One of this module's scene texts (its first line is ``name = "..."``).
    name
        The new scene name (written as a TOML basic string; quotes and backslashes escaped).

    Returns
    -------
    str
        The same scene under the new name.
    """
    first, _, rest = text.partition("\n")
    if not first.startswith("name = "):
        raise ValueError("the scene text must start with its name line")
    escaped = name.replace("\\", "\\\\").replace('"', '\\"')
    return f'name = "{escaped}"\n{rest}'
