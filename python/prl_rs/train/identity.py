"""What a run is: the code that trained it, recorded next to its config.

``run_info.json`` in the run dir holds the git commit of the package source
at the start of training (``+dirty`` when the working tree had uncommitted
changes, ``unknown`` outside a git checkout) and, when a run was resumed
under other code, every commit that trained part of it.
"""

from __future__ import annotations

import json
import os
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


def read_run_info(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / INFO_FILE
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return {}


def record_run_info(run_dir: Path, resumed: bool) -> dict[str, Any]:
    """Write (or, on resume, extend) run_info.json atomically; returns it."""
    commit = git_commit()
    info = read_run_info(run_dir) if resumed else {}
    commits = list(info.get("commits", []))
    if commit not in commits:
        commits.append(commit)
    info = {"git_commit": info.get("git_commit", commit), "commits": commits}
    tmp = Path(run_dir) / (INFO_FILE + ".tmp")
    tmp.write_text(json.dumps(info, indent=2) + "\n")
    os.replace(tmp, Path(run_dir) / INFO_FILE)
    return info
