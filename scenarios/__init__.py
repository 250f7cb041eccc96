"""The scenario files shipped with fuzzyslip (TOML, docs/scenarios.md).

This file only makes the folder the package ``fuzzyslip.scenarios``, so that an installed
fuzzyslip finds them (``fuzzyslip run paper_case1``) whatever the current folder.
"""
