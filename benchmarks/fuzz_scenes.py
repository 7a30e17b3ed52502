"""Fuzzed scenes (issue 16): mutations of the bundled scenes, each solved in a child with a memory limit and a timeout.

Mutations of every ``examples/scenes/*.toml`` and ``benchmarks/scenes/*.toml``:
wrong types, special numbers (nan, inf, 1e30, 1e308, 2^63 - 1, ...), values
at the stated limits (1e6, 1e4, 1e-6, ...), small jitter (most of those solve), sizes
(horizon 10^3-10^9, obstacles copied 10-10^5 times), nesting (arrays and
tables 20-100,000 deep), bytes (flips, truncation, NUL, invalid UTF-8, a
50 MB key) and devices (``/dev/zero``, ``/dev/urandom``, a FIFO, a
directory, a symlink to a device).  Each case runs ``modcore solve CASE
--time-limit T --quiet --json OUT`` in a forked child (the parent has
imported modcore and the solvers, so a child starts in milliseconds) with
``resource.setrlimit(RLIMIT_AS)`` and a wall timeout, and is classed:

- ``clean refusal``: exit 2, one line ``modcore: error: ...`` (at most 1000 characters)
- ``solved``: exit 0, a verified plan; ``no solution``: exit 1, a result without one (time limit, infeasible)
- ``refusal not one line``: exit 2 with more than one line or a longer one
- ``traceback``: an exception escaped (a Python traceback)
- ``hang``: still running at the timeout (killed)
- ``memory blow-up``: MemoryError, or killed by a signal under the memory limit
- ``solver input error``: the solver refused the model (SCIP "error in input data", "Invalid value", a result
  ``error`` from the backend)

    python benchmarks/fuzz_scenes.py [--cases 1500] [--time-limit 0.5] [--timeout 60] [--memory-gb 4]
                                     [--seed 16] [--sample N] [--keep DIR] [--csv OUT.csv]

The target is 0 in every class but the first three.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import csv
import io
import json
import math
import os
import random
import resource
import signal
import sys
import tempfile
import time
import tomllib
import traceback
from pathlib import Path
from typing import Any, Callable, Iterator

ROOT = Path(__file__).resolve().parent.parent
BASES = sorted((ROOT / "examples" / "scenes").glob("*.toml")) + sorted((ROOT / "benchmarks" / "scenes").glob("*.toml"))

SPECIAL_NUMBERS: list[Any] = [float("nan"), float("inf"), float("-inf"), 0, -0.0, -1, 1e-308, 1e-9, 1e6 + 1, 1e7,
                              1e30, -1e30, 1e100, 1e300, 1e308, -1e308, 2**53 + 1, 2**63 - 1, -(2**63)]
EDGE_NUMBERS: list[Any] = [1e6, -1e6, 1e4, -1e4, 1e-6, 1e3, 9.99e5, 1e-300, 5e-324]
WRONG_TYPES: list[Any] = ["text", "", True, False, [], [1, 2, 3], {}, {"a": 1}, [[1.0, 2.0]], ["1", "2"]]
CLASSES = ["clean refusal", "solved", "no solution", "refusal not one line", "traceback", "hang", "memory blow-up",
           "solver input error"]
SOLVER_ERRORS = ("error in input data", "paramset.c", "] ERROR:", "Error <-")
"""What SCIP prints when it refuses its input ("[paramset.c:165] ERROR: Invalid value <1e+300> ...")."""


# ---- a small TOML writer (every table inline, so any mutated value can be written) ------------------------
def toml_value(value: Any) -> str:
    """``value`` as TOML text (iterative nesting through recursion is fine: depth is bounded by the mutation)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(type(value))


def toml_text(data: dict[str, Any]) -> str:
    """A whole scene as ``key = value`` lines."""
    return "".join(f"{json.dumps(str(k))} = {toml_value(v)}\n" for k, v in data.items())


def deep(depth: int, table: bool) -> str:
    """An array or inline table ``depth`` deep, as text (no recursion)."""
    return ("{a = " * depth + "1" + "}" * depth) if table else ("[" * depth + "]" * depth)


# ---- mutations -----------------------------------------------------------------------------------------------
def _paths(data: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Every key path to a leaf or container in the parsed scene."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data[:3]):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


def _set(data: Any, path: tuple, value: Any) -> None:
    for key in path[:-1]:
        data = data[key]
    data[path[-1]] = value


def _numeric_paths(data: dict[str, Any]) -> list[tuple]:
    paths = []
    for path in _paths(data):
        target: Any = data
        for key in path:
            target = target[key]
        if isinstance(target, (int, float)) and not isinstance(target, bool):
            paths.append(path)
    return paths


class Case:
    """One fuzzed input: a file to write (text or bytes) or a special path, and its mutation class."""

    def __init__(self, kind: str, label: str, content: str | bytes | None = None, path: str | None = None) -> None:
        self.kind, self.label, self.content, self.path = kind, label, content, path


def mutate(rng: random.Random, base: Path) -> Case:
    """One random mutation of ``base``."""
    text = base.read_text()
    data = tomllib.loads(text)
    kind = rng.choice(["type", "special", "special", "size", "nesting", "bytes", "keys", "device", "edge", "benign"])
    name = base.stem
    if kind == "edge":  # values at the stated limits: accepted ones must reach the solver with valid input
        paths = _numeric_paths(data)
        chosen = [rng.choice(paths) for _ in range(rng.choice([1, 2]))]
        values = [rng.choice(EDGE_NUMBERS) for _ in chosen]
        for path, value in zip(chosen, values):
            _set(data, path, value)
        label = ", ".join(f"{'.'.join(map(str, p))} = {v!r}" for p, v in zip(chosen, values))
        return Case(kind, f"{name}: {label}", toml_text(data))
    if kind == "benign":  # small changes a user makes: most are solved
        for path in rng.sample(_numeric_paths(data), k=min(3, len(_numeric_paths(data)))):
            target: Any = data
            for key in path[:-1]:
                target = target[key]
            old = target[path[-1]]
            target[path[-1]] = max(2, int(old * rng.uniform(0.5, 1.5))) if path == ("horizon",) else (
                old * rng.uniform(0.8, 1.2) if isinstance(old, float) else old)
        return Case(kind, f"{name}: jittered", toml_text(data))
    if kind == "type":
        path = rng.choice(list(_paths(data)))
        _set(data, path, rng.choice(WRONG_TYPES))
        return Case(kind, f"{name}: {'.'.join(map(str, path))} = wrong type", toml_text(data))
    if kind == "special":
        paths = _numeric_paths(data)
        count = rng.choice([1, 1, 1, 2, 3])
        chosen = [rng.choice(paths) for _ in range(count)]
        values = [rng.choice(SPECIAL_NUMBERS) for _ in chosen]
        for path, value in zip(chosen, values):
            _set(data, path, value)
        label = ", ".join(f"{'.'.join(map(str, p))} = {v!r}" for p, v in zip(chosen, values))
        return Case(kind, f"{name}: {label}", toml_text(data))
    if kind == "size":
        what = rng.choice(["horizon", "horizon", "obstacles", "both"])
        label = []
        if what in ("horizon", "both"):
            data["horizon"] = rng.choice([500, 1000, 2000, 10**4, 10**5, 10**6, 10**9, 2**63 - 1])
            label.append(f"horizon = {data['horizon']}")
        if what in ("obstacles", "both") and data.get("obstacles"):
            factor = rng.choice([10, 100, 1000, 10**4, 10**5])
            originals = data["obstacles"]
            copies = []
            for i in range(min(factor * len(originals), 100_000)):
                copy = dict(originals[i % len(originals)])
                copy["name"] = f"{copy.get('name', 'o')}_{i}"
                position = copy.get("position", [0.0, 0.0])
                if isinstance(position, list) and len(position) == 2:
                    copy["position"] = [position[0] + 30.0 * (i // len(originals) + 1), position[1]]
                copies.append(copy)
            data["obstacles"] = copies
            label.append(f"{len(copies)} obstacles")
        return Case(kind, f"{name}: {', '.join(label)}", toml_text(data))
    if kind == "nesting":
        depth = rng.choice([20, 100, 999, 1000, 5000, 100_000])
        table = rng.random() < 0.5
        key = rng.choice(["description", "name", "horizon", "robot.start", "weights.alpha_r", "obstacles"])
        body = toml_text({k: v for k, v in data.items() if k != key.split(".")[0]})
        if "." in key:
            top, leaf = key.split(".")
            inner = {k: v for k, v in data.get(top, {}).items() if k != leaf}
            body += f"{top} = {{{', '.join(f'{k} = {toml_value(v)}' for k, v in inner.items())}, {leaf} = {deep(depth, table)}}}\n"
        else:
            body += f"{key} = {deep(depth, table)}\n"
        return Case(kind, f"{name}: {key} {depth}-deep {'tables' if table else 'arrays'}", body)
    if kind == "keys":
        action = rng.choice(["drop", "unknown", "duplicate", "huge key", "huge string"])
        if action == "drop":
            path = rng.choice(list(_paths(data)))
            target: Any = data
            for key in path[:-1]:
                target = target[key]
            del target[path[-1]]
            return Case(kind, f"{name}: {'.'.join(map(str, path))} dropped", toml_text(data))
        if action == "unknown":
            return Case(kind, f"{name}: unknown key", text + "\ncolour = 'red'\n" if rng.random() < 0.5
                        else text.replace("[robot]", "[robot]\nwheels = 4", 1))
        if action == "duplicate":
            return Case(kind, f"{name}: duplicate key", text.replace("horizon =", "horizon = 3\nhorizon =", 1))
        size = rng.choice([10**5, 10**6, 3 * 10**6, 50 * 10**6])
        if action == "huge key":
            return Case(kind, f"{name}: a {size:,}-character key", text + f"\n{'k' * size} = 1\n")
        return Case(kind, f"{name}: a {size:,}-character name", text.replace('name = "', 'name = "' + "x" * size, 1))
    if kind == "bytes":
        raw = bytearray(text.encode())
        action = rng.choice(["flip", "truncate", "nul", "latin1", "bom", "random"])
        if action == "flip":
            for _ in range(rng.randint(1, 8)):
                raw[rng.randrange(len(raw))] = rng.randrange(256)
        elif action == "truncate":
            raw = raw[: rng.randrange(len(raw))]
        elif action == "nul":
            raw.insert(rng.randrange(len(raw)), 0)
        elif action == "latin1":
            raw = bytearray(text.replace("name = \"", "name = \"caf\xe9", 1).encode("latin-1", "replace"))
        elif action == "bom":
            raw = bytearray(b"\xef\xbb\xbf") + raw
        else:
            raw = bytearray(rng.randbytes(rng.choice([0, 10, 1000, 100_000])))
        return Case(kind, f"{name}: bytes {action}", bytes(raw))
    device = rng.choice(["/dev/zero", "/dev/urandom", "/dev/null", "fifo", "directory", "symlink", "missing"])
    return Case("device", f"{device}", path=device)


def cases(count: int, seed: int) -> Iterator[Case]:
    """``count`` mutations, cycling over the bundled scenes, reproducible from ``seed``."""
    rng = random.Random(seed)
    for index in range(count):
        while True:
            try:
                yield mutate(rng, BASES[index % len(BASES)])
                break
            except (KeyError, IndexError, ValueError, TypeError):  # a mutation this scene has no place for
                continue


# ---- running one case in a child ---------------------------------------------------------------------------------
def materialise(case: Case, folder: Path, index: int) -> str:
    """The path ``modcore solve`` is given for ``case``."""
    if case.path is None:
        target = folder / f"case{index}.toml"
        if isinstance(case.content, bytes):
            target.write_bytes(case.content)
        else:
            target.write_text(case.content or "", encoding="utf-8")
        return str(target)
    special = {"fifo": folder / f"fifo{index}", "directory": folder / f"dir{index}",
               "symlink": folder / f"link{index}.toml", "missing": folder / f"missing{index}.toml"}
    if case.path == "fifo":
        os.mkfifo(special["fifo"])
    elif case.path == "directory":
        special["directory"].mkdir()
    elif case.path == "symlink":
        special["symlink"].symlink_to("/dev/zero")
    return str(special.get(case.path, case.path))


def run_child(argv: list[str], out: Path, memory_bytes: int, timeout: float) -> tuple[str, int | None, float]:
    """Fork, run ``modcore ARGV`` under the limits; ``(how it ended, exit code, seconds)``."""
    start = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # the child
        code = 70
        try:
            os.setsid()
            resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
            fd = os.open(out, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(fd, 1)
            os.dup2(fd, 2)
            sys.stdout = io.TextIOWrapper(os.fdopen(1, "wb", buffering=0), write_through=True)
            sys.stderr = sys.stdout
            from modcore.cli import main

            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 2
        except MemoryError:
            print("MemoryError", flush=True)
            code = 71
        except BaseException:  # noqa: BLE001 - exactly what the fuzz looks for
            traceback.print_exc()
            code = 70
        finally:
            with contextlib.suppress(Exception):
                sys.stdout.flush()
            os._exit(code if isinstance(code, int) else 70)
    deadline = start + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            seconds = time.perf_counter() - start
            if os.WIFSIGNALED(status):
                return f"signal {os.WTERMSIG(status)}", None, seconds
            return "exit", os.WEXITSTATUS(status), seconds
        if time.perf_counter() > deadline:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return "timeout", None, time.perf_counter() - start
        time.sleep(0.01)


def classify(ended: str, code: int | None, output: str, result: dict | None) -> str:
    """The class of one case (:data:`CLASSES`)."""
    if ended == "timeout":
        return "hang"
    if "MemoryError" in output or code == 71 or ended.startswith("signal"):
        return "memory blow-up"
    if "Traceback (most recent call last)" in output or code == 70:
        return "traceback"
    if any(marker in output for marker in SOLVER_ERRORS):
        return "solver input error"
    if result is not None and result.get("status") == "error":
        return "solver input error"
    if code == 2:
        lines = output.strip().splitlines()
        if len(lines) == 1 and lines[0].startswith("modcore: error:") and len(lines[0]) <= 1000:
            return "clean refusal"
        return "refusal not one line"
    if code == 0:
        return "solved"
    if code == 1:
        return "no solution"
    return "traceback"


def main(argv: list[str] | None = None) -> int:
    """Run the fuzz and print the class table (markdown)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=1500)
    parser.add_argument("--time-limit", type=float, default=0.5, help="modcore solve --time-limit of each case")
    parser.add_argument("--timeout", type=float, default=60.0, help="wall seconds before a case is a hang")
    parser.add_argument("--memory-gb", type=float, default=4.0, help="RLIMIT_AS of each child")
    parser.add_argument("--seed", type=int, default=16)
    parser.add_argument("--keep", type=Path, help="keep the cases that are not clean refusals or solved here")
    parser.add_argument("--csv", type=Path, help="one row per case")
    args = parser.parse_args(argv)

    # Import everything a child needs once, here: a forked child then starts at once.
    import modcore.cli  # noqa: F401
    from modcore.plugin import default_registry

    for name in default_registry().names("backend", available_only=True):
        default_registry().get("backend", name)
    with contextlib.suppress(ImportError):
        import pyscipopt  # noqa: F401

    counts: collections.Counter[str] = collections.Counter()
    by_kind: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    rows, worst = [], []
    started = time.perf_counter()
    memory = int(args.memory_gb * 2**30)
    with tempfile.TemporaryDirectory(prefix="modcore-fuzz-") as tmp:
        folder = Path(tmp)
        for index, case in enumerate(cases(args.cases, args.seed)):
            path = materialise(case, folder, index)
            out, result_file = folder / f"out{index}.txt", folder / f"result{index}.json"
            argv_case = ["solve", path, "--time-limit", str(args.time_limit), "--quiet", "--json", str(result_file)]
            ended, code, seconds = run_child(argv_case, out, memory, args.timeout)
            output = out.read_text(errors="replace")[:20_000] if out.exists() else ""
            result = None
            if result_file.exists():
                with contextlib.suppress(ValueError, OSError):
                    result = json.loads(result_file.read_text())
            verdict = classify(ended, code, output, result)
            counts[verdict] += 1
            by_kind[case.kind][verdict] += 1
            first_line = (output.strip().splitlines() or [""])[0][:200]
            rows.append({"index": index, "kind": case.kind, "case": case.label[:200], "class": verdict,
                         "exit": code if code is not None else ended, "seconds": round(seconds, 2),
                         "message": first_line})
            if verdict not in ("clean refusal", "solved", "no solution"):
                worst.append(rows[-1])
                if args.keep:
                    args.keep.mkdir(parents=True, exist_ok=True)
                    (args.keep / f"case{index}.txt").write_text(f"{case.label}\n{output[:5000]}")
            for leftover in (out, result_file, Path(path)):
                with contextlib.suppress(OSError):
                    if leftover.is_dir() and not leftover.is_symlink():
                        leftover.rmdir()
                    elif str(leftover).startswith(tmp):
                        leftover.unlink()
            if (index + 1) % 100 == 0:
                print(f"{index + 1} cases, {time.perf_counter() - started:.0f} s: {dict(counts)}", file=sys.stderr,
                      flush=True)
    elapsed = time.perf_counter() - started
    if args.csv:
        with open(args.csv, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    kinds = sorted(by_kind)
    print(f"{args.cases} cases, seed {args.seed}, --time-limit {args.time_limit}, timeout {args.timeout:g} s, "
          f"memory {args.memory_gb:g} GB, {elapsed:.0f} s\n")
    print("| class | " + " | ".join(kinds) + " | all |")
    print("|---|" + "---:|" * (len(kinds) + 1))
    for verdict in CLASSES:
        print(f"| {verdict} | " + " | ".join(str(by_kind[k][verdict]) for k in kinds) + f" | {counts[verdict]} |")
    print("| all | " + " | ".join(str(sum(by_kind[k].values())) for k in kinds) + f" | {sum(counts.values())} |")
    for row in worst[:30]:
        print(f"\n{row['class']}: {row['case']} -> {row['message']}")
    bad = sum(counts[c] for c in CLASSES[3:])
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
