"""Shipped sweep files (package data): table1.toml."""
