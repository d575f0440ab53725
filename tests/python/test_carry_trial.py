"""benchmarks/carry_trial.sh: a trial packed on one machine unpacks byte for byte on the next."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "carry_trial.sh"
TRIAL = "belief-static-partial-rl.episodes=10000+rl.value_states=afterstate-seed2"

pytestmark = pytest.mark.skipif(shutil.which("zstd") is None, reason="needs the zstd command")


def _carry(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SCRIPT), *args], cwd=cwd, capture_output=True, text=True)


def _fake_sweep(root: Path) -> dict[str, bytes]:
    sweep = root / "runs" / "sweep-demo"
    files = {
        "sweep.json": b'{"format": 1}',
        "sweep.toml": b"config = 'paper'\n",
        f"trials/{TRIAL}/checkpoint.pt": os.urandom(1 << 16) * 4,  # repeats, like replay frames
        f"trials/{TRIAL}/log.csv": b"phase,episode\nil_train,0\n",
        f"trials/{TRIAL}/tb/events.out": b"\x00\x01",
    }
    for rel, data in files.items():
        (sweep / rel).parent.mkdir(parents=True, exist_ok=True)
        (sweep / rel).write_bytes(data)
    return files


def test_save_then_restore_on_a_new_machine_is_exact(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    files = _fake_sweep(old)
    saved = _carry(old, "save", "demo", TRIAL)
    assert saved.returncode == 0, saved.stderr
    archive = old / "carry" / f"sweep-demo--{TRIAL}.tar.zst"
    assert archive.stat().st_size < len(files[f"trials/{TRIAL}/checkpoint.pt"]) / 2

    (new / "carry").mkdir(parents=True)
    shutil.copy(archive, new / "carry")
    restored = _carry(new, "restore", "demo", TRIAL)
    assert restored.returncode == 0, restored.stderr
    for rel, data in files.items():
        assert (new / "runs" / "sweep-demo" / rel).read_bytes() == data, rel


def test_restore_keeps_this_machines_manifest_and_never_overwrites(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    _fake_sweep(old)
    assert _carry(old, "save", "demo", TRIAL).returncode == 0
    (new / "carry").mkdir(parents=True)
    shutil.copytree(old / "carry", new / "carry", dirs_exist_ok=True)
    manifest = new / "runs" / "sweep-demo" / "sweep.json"
    manifest.parent.mkdir(parents=True)
    manifest.write_text('{"format": 1, "here": true}')

    assert _carry(new, "restore", "demo", TRIAL).returncode == 0
    assert manifest.read_text() == '{"format": 1, "here": true}'
    again = _carry(new, "restore", "demo", TRIAL)
    assert again.returncode == 1 and "not overwriting" in again.stderr


def test_bad_use_is_refused(tmp_path):
    assert _carry(tmp_path, "push", "demo", TRIAL).returncode == 2
    missing = _carry(tmp_path, "save", "demo", TRIAL)
    assert missing.returncode == 1 and "no checkpoint" in missing.stderr
