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
    """Demonstrations of a curved approach to ``target`` from about ``(10, 5) * scale``:
    each a slightly scaled and turned copy of one path, ending exactly at the target."""
    t = np.linspace(0.0, 2.0, n_samples)
    s = t / t[-1]
    envelope = (np.exp(-3 * s) - np.exp(-3)) / (1 - np.exp(-3))
    base = np.c_[10 * envelope, 5 * envelope * np.cos(2.5 * s)]
    demos = []
    for i in range(n_demos):
        c = i - (n_demos - 1) / 2
        turn = 0.08 * c
        rotation = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
        x = scale * (1 + 0.08 * c) * base @ rotation.T + np.asarray(target)
        demos.append(cgmr.Demonstration(t, x))
    return demos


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
