"""Sweeps: train and evaluate a grid of settings (policies x predictors x
observability x seeds x overrides) and summarise it as Table 1.

``python -m prl_rs.sweep run SWEEP.toml`` (docs/sweeps.md). Modules: spec
(the sweep file), trial (one trial as subprocesses), backends (local, ray),
run (the sweep), display (progress), summary (the tables).
"""
