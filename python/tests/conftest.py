"""Shared fixtures: made-up demonstrations, the repository's Rust command line, LASA."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import cgmr

REPOSITORY = Path(__file__).resolve().parents[2]


def curved_demos(n_demos: int = 3, n_samples: int = 120, scale: float = 1.0, target=(0.0, 0.0)):
    """Made-up demonstrations of a curved approach to ``target`` from about
    ``(10, 5) * scale`` over 2 s (the Rust crates' generator)."""
    return cgmr.synthetic(
        demos=n_demos,
        samples=n_samples,
        dt=2.0 / (n_samples - 1),
        scale=10.0 * scale,
        target=np.asarray(target, dtype=float),
    )


@pytest.fixture
def demos():
    return curved_demos()


@pytest.fixture(scope="session")
def learned():
    model, report = cgmr.learn(curved_demos(), components=range(1, 5))
    return model, report


def _cli_command():
    cargo = shutil.which("cargo")
    if cargo is None:
        return None
    return [cargo, "run", "--quiet", "--locked", "-p", "cgmr-cli", "--"]


@pytest.fixture(scope="session")
def rust_cli():
    """Runs the Rust command line ``cgmr`` of this repository (built by cargo on first use).

    Skips when cargo is not on PATH (CI has it, so there these tests always run)."""
    command = _cli_command()
    if command is None:
        pytest.skip("cargo is not on PATH: cannot make Rust model files")

    def run(*args: str) -> str:
        done = subprocess.run(
            command + list(args), cwd=REPOSITORY, capture_output=True, text=True, check=False
        )
        if done.returncode != 0:
            raise AssertionError(f"cgmr {' '.join(args)} failed:\n{done.stderr}")
        return done.stdout

    return run


@pytest.fixture(scope="session")
def lasa_dir():
    """The LASA folder from ``CGMR_LASA_DIR``; the tests that need it skip without it."""
    value = os.environ.get("CGMR_LASA_DIR")
    if not value:
        pytest.skip("CGMR_LASA_DIR is not set: LASA tests skipped")
    return value
