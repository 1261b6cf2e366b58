"""The package version (a leaf: every writer of a file stamps it)."""

__version__ = "0.1.0"
