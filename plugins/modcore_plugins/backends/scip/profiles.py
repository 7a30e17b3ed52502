"""SCIP parameter profiles of the ``scip`` backend (option ``profile``): named tables of SCIP parameters.

``profile = "default"`` leaves SCIP's own settings; ``profile = "mod"`` sets
:data:`MOD_PROFILE`, chosen by measurement on the MOD models (issue 15 item
2: ``benchmarks/scip_profile.py``, one setting at a time against SCIP's
defaults, every run warm-started; the figures are in
``benchmarks/ENCODINGS.md``, section "SCIP profile for MOD").  The backend's
raw ``parameters`` are set after the profile, so they override it.
"""

from __future__ import annotations

from typing import Any, Mapping

MOD_PROFILE: Mapping[str, Any] = {
    # factors run (benchmarks/scip_profile_runs/factors.md, 25 s, 3 repeats, warm-started): with both NLP
    # heuristics off the proofs were 2.27x (fig2 T = 20) and 1.65x (corridor_small) faster than SCIP's defaults
    # and the median gap smaller on all four scenes stopped at the limit (grid9 59 %, grid16 6 %, random20 10 %,
    # one-way corridor 1 % of default's gap closed), no proof or incumbent lost; the only factor of five that lost
    # nothing (separating/maxroundsroot = 5, aggressive presolve, pscost branching and presolving/maxrestarts = 0
    # each ended grid9 with a worse median objective, and were left out); confirmed through profile = "mod" in a
    # second run (scip_profile_runs/mod.md): proofs 2.77x and 1.57x faster, 7-91 % of default's gap closed
    "heuristics/subnlp/freq": -1,  # sub-NLP heuristic (Ipopt on the epigraph rows) off: see above
    "heuristics/mpec/freq": -1,  # MPEC heuristic (Ipopt again) off: measured together with subnlp, see above
}
"""SCIP parameters of ``profile = "mod"``; each comment names the measurement that chose the setting."""

PROFILES: Mapping[str, Mapping[str, Any]] = {"default": {}, "mod": MOD_PROFILE}
"""Every profile by name: the SCIP parameters it sets (``default``: none)."""


def profile_parameters(name: str) -> dict[str, Any]:
    """The SCIP parameters of profile ``name`` (a name of :data:`PROFILES`; the option's domain checks it)."""
    return dict(PROFILES[name])
