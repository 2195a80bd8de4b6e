"""The layers (docs/architecture.md): `lint-imports` keeps the import-linter contracts of
pyproject.toml (each layer imports only the layers below it, planner never imports api, the
methods apart, no cycles between sibling modules), so an import that goes up fails here."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_import_contracts_are_kept():
    lint = Path(sys.executable).parent / "lint-imports"
    done = subprocess.run([str(lint), "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout


def test_an_upward_import_is_caught(tmp_path):
    """The contract is live: in a copy of the tree, a module of the model that imports the
    solvers breaks it."""
    for part in ("planner", "api", "problems"):
        shutil.copytree(ROOT / part, tmp_path / part, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / "planner" / "model" / "_upward_probe.py").write_text("from ..solve import plan  # noqa: F401\n")
    lint = Path(sys.executable).parent / "lint-imports"
    done = subprocess.run([str(lint), "--no-cache", "--contract", "planner-layers"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(tmp_path)})
    assert done.returncode != 0
    assert "planner.model._upward_probe -> planner.solve" in done.stdout
