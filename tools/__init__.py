"""Measurement scripts, outside the library packages: run from the repository root as
``python -m tools.NAME``. Each prints a table that a document under docs/ quotes."""
