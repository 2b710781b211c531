"""The package version (one definition, read by the CLI and the run metadata)."""

__version__ = "0.1.0"
