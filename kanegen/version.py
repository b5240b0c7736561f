"""The version of kanegen: its one source (pyproject.toml reads it; the generated code and the
build manifest record it)."""
__version__ = "0.2.0"
