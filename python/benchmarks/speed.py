"""Speed from Python: cgmr against scikit-learn's GaussianMixture and the ``gmr`` package on
the same data, in one run, interleaved (every round times each contender once; the table
reports the median round).

    python python/benchmarks/speed.py            # installs gmr / scikit-learn if missing

The data: 7 made-up 2-D demonstrations of 1000 samples each (the size of a LASA motion),
as (position, velocity) rows for the mixtures. Prints a Markdown table.
"""

from __future__ import annotations

import importlib
import platform
import statistics
import subprocess
import sys
import time
import warnings

import numpy as np


def ensure(module: str, package: str) -> None:
    try:
        importlib.import_module(module)
    except ImportError:
        subprocess.check_call([sys.executable, "-m", "pip", "install", "--quiet", package])


ensure("sklearn", "scikit-learn")
ensure("gmr", "gmr")

import gmr  # noqa: E402
import sklearn  # noqa: E402
from sklearn.mixture import GaussianMixture as SkMixture  # noqa: E402

import cgmr  # noqa: E402

ROUNDS = 7
K = 6


def demonstrations(n_demos: int = 7, n_samples: int = 1000):
    t = np.linspace(0.0, 4.0, n_samples)
    s = t / t[-1]
    envelope = (np.exp(-3 * s) - np.exp(-3)) / (1 - np.exp(-3))
    base = np.c_[40 * envelope, 20 * envelope * np.cos(2.5 * s)]
    demos = []
    for i in range(n_demos):
        c = i - (n_demos - 1) / 2
        turn = 0.05 * c
        rotation = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
        demos.append(cgmr.Demonstration(t, (1 + 0.05 * c) * base @ rotation.T))
    return demos


def timed(function, repeat: int = 1) -> float:
    """Seconds per call of ``function`` (called ``repeat`` times)."""
    start = time.perf_counter()
    for _ in range(repeat):
        function()
    return (time.perf_counter() - start) / repeat


def main() -> None:
    # scikit-learn warns when a large K does not converge within max_iter; it is timed anyway.
    warnings.filterwarnings("ignore", module="sklearn")
    demos = demonstrations()
    joint = np.vstack([np.c_[d.x, d.v] for d in demos])
    model, report = cgmr.learn(demos)
    cg_mixture = cgmr.GaussianMixture(K, random_state=0).fit(joint)
    sk_mixture = SkMixture(K, random_state=0).fit(joint)
    gmr_mixture = gmr.GMM(K, random_state=0)
    gmr_mixture.from_samples(joint)
    cg_regression = cg_mixture.regression(2)
    x = demos[0].start.copy()
    points = np.random.default_rng(0).uniform(-10, 45, size=(10_000, 2))
    controller = model.controller(x)
    out = np.empty(2)
    x_row = x[None, :]

    def sweep_sklearn():
        best = min(
            (SkMixture(k, random_state=0).fit(joint) for k in range(1, 16)),
            key=lambda m: m.bic(joint),
        )
        return best

    def sweep_cgmr_mixture():
        return min(
            (cgmr.GaussianMixture(k, random_state=0).fit(joint) for k in range(1, 16)),
            key=lambda m: m.bic(joint),
        )

    contenders = {
        # name: (group, function, calls per timing)
        "cgmr.learn (BIC over K = 1..15, gains, area)": ("learn", lambda: cgmr.learn(demos), 1),
        "cgmr.GaussianMixture BIC sweep K = 1..15": ("learn", sweep_cgmr_mixture, 1),
        "scikit-learn GaussianMixture BIC sweep K = 1..15": ("learn", sweep_sklearn, 1),
        f"cgmr.GaussianMixture fit, K = {K}": ("fit", lambda: cgmr.GaussianMixture(K, random_state=0).fit(joint), 3),
        f"scikit-learn GaussianMixture fit, K = {K}": ("fit", lambda: SkMixture(K, random_state=0).fit(joint), 3),
        f"gmr GMM.from_samples, K = {K}": ("fit", lambda: gmr.GMM(K, random_state=0).from_samples(joint), 3),
        "cgmr Controller.step(x, dt, v) (into v)": ("step", lambda: controller.step(x, 0.002, out), 20_000),
        "cgmr Controller.step(x, dt)": ("step", lambda: controller.step(x, 0.002), 20_000),
        f"cgmr Gmr.predict(x), K = {K}": ("step", lambda: cg_regression.predict(x), 20_000),
        f"gmr GMM.predict([0, 1], x), K = {K}": ("step", lambda: gmr_mixture.predict([0, 1], x_row), 2_000),
        "cgmr Model.velocity(X), 10k points": ("batch", lambda: model.velocity(points), 5),
        f"cgmr Gmr.predict(X), 10k points, K = {K}": ("batch", lambda: cg_regression.predict(points), 5),
        f"gmr GMM.predict([0, 1], X), 10k points, K = {K}": ("batch", lambda: gmr_mixture.predict([0, 1], points), 5),
        f"cgmr GaussianMixture.score_samples, 7k rows, K = {K}": ("batch", lambda: cg_mixture.score_samples(joint), 5),
        f"scikit-learn score_samples, 7k rows, K = {K}": ("batch", lambda: sk_mixture.score_samples(joint), 5),
    }
    samples = {name: [] for name in contenders}
    for _ in range(ROUNDS):
        for name, (_, function, calls) in contenders.items():
            samples[name].append(timed(function, calls))

    print(
        f"Python {platform.python_version()}, NumPy {np.__version__}, scikit-learn "
        f"{sklearn.__version__}, gmr {getattr(gmr, '__version__', '?')}, cgmr {cgmr.__version__}; "
        f"{len(demos)} demonstrations x 1000 samples (2-D), {len(joint)} joint rows; "
        f"cgmr.learn chose K = {report.n_components}; median of {ROUNDS} interleaved rounds.\n"
    )
    print("| what | time per call | vs. fastest of its group |")
    print("|---|---:|---:|")
    groups = {}
    for name, (group, _, _) in contenders.items():
        groups.setdefault(group, []).append(name)
    for group, names in groups.items():
        fastest = min(statistics.median(samples[n]) for n in names)
        for name in names:
            median = statistics.median(samples[name])
            print(f"| {name} | {format_time(median)} | {median / fastest:.1f}x |")


def format_time(seconds: float) -> str:
    if seconds >= 1.0:
        return f"{seconds:.2f} s"
    if seconds >= 1e-3:
        return f"{seconds * 1e3:.1f} ms"
    if seconds >= 1e-6:
        return f"{seconds * 1e6:.1f} us"
    return f"{seconds * 1e9:.0f} ns"


if __name__ == "__main__":
    main()
