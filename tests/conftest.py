"""Shared fixtures: where the measured reference data of other labs live."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("WORKBENCH_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of ``../shared/data``; fails loudly in CI when missing, skips elsewhere."""
    if not SHARED_DATA.is_dir():
        msg = f"measured reference data not found at {SHARED_DATA}"
        if os.environ.get("CI"):
            pytest.fail(msg + " (CI is set: these tests must run)")
        pytest.skip(msg)
    return SHARED_DATA


@pytest.fixture(scope="session")
def repo() -> Path:
    """Root of the repository."""
    return REPO


@pytest.fixture(scope="session")
def load_script():
    """Import a script of the repository (not a package module) by its path from the root."""
    import importlib.util
    import sys

    def load(relative: str):
        path = REPO / relative
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # dataclasses look their module up
        spec.loader.exec_module(module)
        return module

    return load
