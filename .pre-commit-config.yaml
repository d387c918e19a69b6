# `pip install pre-commit && pre-commit install`: ruff's lint and format on every commit, as `make lint` checks.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff-check
        args: [--fix]
      - id: ruff-format
  - repo: local
    hooks:
      - id: pyright
        name: pyright (drake_cell/)
        entry: .venv/bin/pyright
        language: system
        types: [python]
        pass_filenames: false
