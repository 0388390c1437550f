"""Helpers shared by the tests (importable as ``helpers.*``: pytest puts tests/ on
sys.path, see ``pythonpath`` in pyproject.toml)."""
