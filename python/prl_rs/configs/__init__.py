"""Shipped trainer configs (package data): paper.toml, quick.toml."""
