"""What machine a bench run ran on: host, CPU, Python, modcore and solver versions."""

from __future__ import annotations

import functools
import os
import platform
from importlib import metadata
from pathlib import Path
from typing import Any


@functools.lru_cache(maxsize=None)
def cpu_model() -> str:
    """The CPU's model name (Linux ``/proc/cpuinfo``; ``platform.processor()`` elsewhere)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(distribution: str) -> str | None:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


@functools.lru_cache(maxsize=None)
def source_revision() -> str | None:
    """``git describe --always --dirty`` of the modcore source tree, if it is a git checkout."""
    import subprocess

    folder = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(folder), "describe", "--always", "--dirty"], capture_output=True,
                             text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def machine_info(backend: str | None = None) -> dict[str, Any]:
    """Host, CPU, core count, OS, Python, modcore and the backend's solver module versions."""
    info: dict[str, Any] = {
        "host": platform.node(),
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "os": platform.platform(),
        "python": platform.python_version(),
        "modcore": _version("modcore"),
        "revision": source_revision(),
    }
    if backend:
        try:
            from modcore.plugin import default_registry

            cls = default_registry().get("backend", backend)
            info["solver"] = {m: _version(m) for m in getattr(cls, "requires_modules", ())}
        except Exception:  # noqa: BLE001 - machine facts are best effort
            pass
    return info
