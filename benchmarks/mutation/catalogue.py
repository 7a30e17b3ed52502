"""Print the mutant catalogue of tests/broken_plugins as the markdown table of docs/conformance.md."""
import sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))
from broken_plugins import catalogue, must_fail
from modcore.testing import as_subject

rows = []
for m in catalogue():
    kind = as_subject(m).kind
    doc = (m.__doc__ or "").strip().splitlines()[0].rstrip(".")
    checks = ", ".join(f"`{n}`" for n in must_fail(m))
    rows.append((kind, m.name, doc.replace("|", "\\|"), checks))
order = {"backend": 0, "encoding": 1, "slicing": 2, "dynamics": 3}
rows.sort(key=lambda r: (order[r[0]], r[1]))
print(f"{len(rows)} mutants: " + ", ".join(f"{sum(r[0] == k for r in rows)} {k}" for k in order) + ".\n")
print("| kind | mutant | its fault | must fail |")
print("|---|---|---|---|")
for r in rows:
    print(f"| {r[0]} | `{r[1]}` | {r[2]} | {r[3]} |")
