"""Long computations release the GIL: another Python thread keeps running meanwhile."""

import threading
import time

import numpy as np

import cgmr
from conftest import curved_demos


def largest_gap_while(work):
    """Runs ``work`` in a thread and returns (its duration, the longest time the main
    thread could not run Python while it ran)."""
    span = {}

    def worker():
        span["start"] = time.perf_counter()
        work()
        span["end"] = time.perf_counter()

    thread = threading.Thread(target=worker)
    stamps = []
    thread.start()
    while thread.is_alive():
        stamps.append(time.perf_counter())
    thread.join()
    inside = [t for t in stamps if span["start"] <= t <= span["end"]]
    points = [span["start"]] + inside + [span["end"]]
    return span["end"] - span["start"], max(b - a for a, b in zip(points, points[1:]))


def check_released(work):
    # With the GIL held for the whole call the main thread would be frozen for all of it
    # (one gap the size of the call); released, it keeps stamping. Half the call leaves a
    # wide margin for a loaded machine without letting a held GIL pass.
    duration, gap = largest_gap_while(work)
    assert gap < 0.5 * duration, (duration, gap)


def test_learning_releases_the_gil():
    demos = curved_demos(n_demos=5, n_samples=1500)
    check_released(lambda: cgmr.learn(demos, components=range(1, 13)))


def test_rollouts_and_batches_release_the_gil():
    model, _ = cgmr.learn(curved_demos(), components=range(1, 4))
    check_released(lambda: model.rollout([10.0, 5.0], dt=2e-6, keep_every=1000))
    X = np.random.default_rng(0).uniform(-10, 10, size=(400_000, 2))
    check_released(lambda: model.velocity(X))
