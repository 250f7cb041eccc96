# For contributors: `pip install pre-commit && pre-commit install` runs these before every commit,
# the same checks .ci/run makes (ruff's version pinned as in the test extra; mypy from the
# project's own venv, which has the types of our dependencies).
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff-check
      - id: ruff-format
  - repo: local
    hooks:
      - id: mypy
        name: mypy (the engine and the public API)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false
