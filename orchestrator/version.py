"""The installed package's version (pyproject.toml's, read from the package metadata)."""

from importlib import metadata

__version__ = metadata.version("fuzzyslip")
