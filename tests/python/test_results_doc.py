"""docs/RESULTS.md's Table 1 and generalisation table against the committed sweep.

Those two tables are written by hand from results/sweep-table1/summary.json;
this catches a figure mistyped or left stale when the sweep gains trials.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from prl_rs.sweep.summary import _ci, _pm

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "RESULTS.md"
SUMMARY = ROOT / "results" / "sweep-table1" / "summary.json"
# the generalisation table's columns, left to right, as eval set names
GENERALISATION_SETS = ["test", "square", "h10", "visible"]


def table_after(heading: str) -> list[list[str]]:
    """The cells of the first markdown table after a heading (header and rule left out)."""
    lines = RESULTS.read_text().splitlines()
    start = lines.index(heading)
    rows, seen = [], False
    for line in lines[start + 1:]:
        if line.startswith("|"):
            seen = True
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif seen:
            break
        elif line.startswith("#"):
            break
    return rows[2:]


def finished_rows(set_name: str) -> list[dict]:
    s = json.loads(SUMMARY.read_text())
    return [r for r in s["eval_sets"][set_name]["rows"] if r["seeds_done"]]


@pytest.fixture(scope="module")
def available():
    if not (RESULTS.is_file() and SUMMARY.is_file()):
        pytest.skip("not a source checkout")


def test_table1_has_the_sweep_s_figures_row_by_row(available):
    doc = table_after("## Table 1 (test set)")
    rows = finished_rows("test")
    assert len(doc) == len(rows), "a row is missing from or extra in RESULTS.md's Table 1"
    for cells, r in zip(doc, rows, strict=True):
        n, m, p = r["seeds_done"], r["mean"], r["pooled_success"]
        want = [f"{n}/{r['seeds_planned']}", _pm(m["success_rate"], n),
                _pm(m["collision_rate"], n), _pm(m["timeout_rate"], n),
                _pm(m["nav_time_mean"], n, 2), _ci(p["ci95"], p["rate"])]
        assert cells[0].startswith(r["method"]), (cells, r["method"])
        assert cells[2:8] == want, f"{cells[0]} ({cells[1]}): RESULTS.md {cells[2:8]}, sweep {want}"


def test_generalisation_table_has_the_sweep_s_figures_row_by_row(available):
    doc = table_after("## Generalisation (trained on circle crossing, 5 humans, invisible robot)")
    per_set = {name: finished_rows(name) for name in GENERALISATION_SETS}
    assert len(doc) == len(per_set["test"])
    for i, cells in enumerate(doc):
        test_row = per_set["test"][i]
        assert cells[0].startswith(test_row["method"]) and cells[2] == str(test_row["seeds_done"])
        for col, name in enumerate(GENERALISATION_SETS, start=3):
            r = per_set[name][i]
            m = r["mean"]
            want = f"{m['success_rate']['mean']:.3f} ({m['collision_rate']['mean']:.3f})"
            assert cells[col] == want, f"{cells[0]} ({cells[1]}), {name}: {cells[col]} != {want}"
