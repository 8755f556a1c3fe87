"""The LASA files (skipped unless CGMR_LASA_DIR names a folder of them)."""

import numpy as np
import pytest

import cgmr


def test_lookup_errors_are_file_errors(tmp_path):
    with pytest.raises(cgmr.FileError, match="does not exist"):
        cgmr.lasa.load("Angle", dir=tmp_path / "missing")
    with pytest.raises(cgmr.InputError, match="unknown LASA motion"):
        cgmr.lasa.load("NoSuchShape", dir=tmp_path)
    assert len(cgmr.lasa.MOTIONS) == 30 and "Angle" in cgmr.lasa.MOTIONS


def test_angle_loads_learns_and_reproduces(lasa_dir):
    motion = cgmr.lasa.load("Angle", dir=lasa_dir)
    assert motion.name == "Angle" and len(motion) == 7
    assert all(d.x.shape == (1000, 2) for d in motion)
    # The environment variable is the same lookup.
    assert cgmr.lasa.find_dir() == lasa_dir
    env = cgmr.lasa.load("Angle")
    assert all(a == b for a, b in zip(env.demos, motion.demos))
    model, report = cgmr.learn(motion, subsample=10)
    assert 1 <= report.n_components <= 15
    for demo in motion:
        rollout = model.rollout(demo.start)
        assert rollout.converged
        # The reproduction follows the demonstration: far closer than the motion's size
        # (LASA motions span ~40 mm; the paper's area-after-DTW values are ~1e2-1e3 mm^2).
        assert cgmr.dtw_distance(demo.x, rollout.positions) / len(rollout) < 5.0
    velocities = np.vstack([model.velocity(d.x, start=d.start) for d in motion])
    assert cgmr.velocity_error(np.vstack([d.v for d in motion]), velocities) < 30.0
