# pre-commit install  -> ruff and the import-layer contracts run before each commit
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.6.9
    hooks:
      - id: ruff
  - repo: local
    hooks:
      - id: import-linter
        name: import-linter (layer contracts in pyproject.toml)
        entry: lint-imports
        language: system
        pass_filenames: false
        types: [python]
