"""Shared fixtures: the repository's root and the command-line tools the bindings are checked
against (``OFUAV_BIN_DIR``, default ``target/debug``; ``cargo xtask test`` builds them)."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


def tool(name: str) -> pathlib.Path:
    """A CLI binary of the workspace; a missing one fails the test (never skips it)."""
    bin_dir = pathlib.Path(os.environ.get("OFUAV_BIN_DIR", ROOT / "target" / "debug"))
    path = bin_dir / name
    if not path.is_file():
        pytest.fail(f"{path} is missing: build it (cargo build -p ofcli) or set OFUAV_BIN_DIR")
    return path
