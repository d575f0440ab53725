"""What a run is: the code that trained it, recorded next to its config.

``run_info.json`` in the run dir holds the git commit of the package source
at the start of training (``+dirty`` when the working tree had uncommitted
changes, ``unknown`` outside a git checkout) and, when a run was resumed
under other code, every commit that trained part of it. Beside them,
``environments`` lists every software and CPU setting that trained part of
it: torch's CPU kernels can differ between versions and instruction sets, so
the same commit and seed can train other weights on another machine.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

INFO_FILE = "run_info.json"


def git_commit(path: Path | None = None) -> str:
    """The commit of the checkout that holds ``path`` (default: this package)."""
    where = Path(path or Path(__file__).resolve().parent)
    try:
        head = subprocess.run(["git", "-C", str(where), "rev-parse", "HEAD"],
                              capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "-C", str(where), "status", "--porcelain",
                                "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    commit = head.stdout.strip()
    return commit + ("+dirty" if dirty.stdout.strip() else "")


def environment() -> dict[str, str]:
    """The software and CPU that train here (what decides bit-for-bit repeats)."""
    import numpy
    import torch

    return {"python": platform.python_version(), "torch": torch.__version__,
            "numpy": numpy.__version__, "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "machine": platform.machine()}


def read_run_info(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / INFO_FILE
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return {}


def record_run_info(run_dir: Path, resumed: bool,
                    extension: dict[str, int] | None = None) -> dict[str, Any]:
    """Write (or, on resume, extend) run_info.json atomically; returns it. ``extension``
    (``--extend``: the RL episodes before and after) is appended to its "extensions"."""
    commit = git_commit()
    info = read_run_info(run_dir) if resumed else {}
    commits = list(info.get("commits", []))
    if commit not in commits:
        commits.append(commit)
    environments = list(info.get("environments", []))
    if (here := environment()) not in environments:
        environments.append(here)
    extensions = list(info.get("extensions", []))
    if extension is not None and extensions[-1:] != [extension]:  # not again after a kill
        extensions.append(extension)
    info = {"git_commit": info.get("git_commit", commit), "commits": commits,
            "environments": environments, **({"extensions": extensions} if extensions else {})}
    tmp = Path(run_dir) / (INFO_FILE + ".tmp")
    tmp.write_text(json.dumps(info, indent=2) + "\n")
    os.replace(tmp, Path(run_dir) / INFO_FILE)
    return info
