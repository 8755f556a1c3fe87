"""cgmr: Contracting GMR for NumPy users.

Learn a robot's point-to-point motion from a few demonstrations as a Gaussian mixture
regression (GMR) velocity field, stabilised by a controller from contraction theory so that
it reaches its target from anywhere. The numerics are the Rust crates of the same name;
arrays go in and come out as NumPy float64 arrays, one row per point.

>>> import numpy as np, cgmr
>>> t = np.linspace(0.0, 1.0, 50)
>>> demos = [cgmr.Demonstration(t, np.c_[(1 - t) * (4 + k), (1 - t) ** 2 * 3]) for k in range(3)]
>>> model, report = cgmr.learn(demos, components=range(1, 4))
>>> model.rollout([5.0, 3.0]).converged
True

Errors are ``cgmr.Error``: ``cgmr.InputError`` (also a ``ValueError``) for bad input,
``cgmr.FileError`` (also an ``OSError``) for files that cannot be read or written.
"""

from __future__ import annotations

from typing import Any, Iterable, Optional, Tuple, Union

from . import lasa
from ._cgmr import (
    REGIONS,
    Controller,
    Demonstration,
    Error,
    FileError,
    Gmr,
    InputError,
    LearnReport,
    Model,
    Rollout,
    dtw_area,
    dtw_distance,
    load,
    read_csv,
    swept_error_area,
    synthetic,
    velocity_error,
    write_csv,
)
from . import _cgmr
from .mixture import GaussianMixture

__version__ = "0.1.0"

__all__ = [
    "REGIONS",
    "Controller",
    "Demonstration",
    "Error",
    "FileError",
    "GaussianMixture",
    "Gmr",
    "InputError",
    "LearnReport",
    "Model",
    "Rollout",
    "dtw_area",
    "dtw_distance",
    "lasa",
    "learn",
    "load",
    "read_csv",
    "swept_error_area",
    "synthetic",
    "velocity_error",
    "write_csv",
]


def _component_range(components: Union[int, range, Iterable[int]]) -> Tuple[int, int]:
    """``(lo, hi)`` of a range of consecutive component counts (or one count)."""
    if isinstance(components, bool):
        raise InputError("components must be an int or a range of ints, not a bool")
    if isinstance(components, int):
        counts = [components]
    else:
        try:
            counts = list(components)
        except TypeError:
            raise InputError(
                f"components must be an int or a range of ints, not {type(components).__name__}"
            ) from None
    if not counts or not all(isinstance(k, int) and not isinstance(k, bool) for k in counts):
        raise InputError("components must be a non-empty range of ints")
    lo, hi = min(counts), max(counts)
    if lo < 1:
        raise InputError(f"components starts at {lo}, expected 1 or more")
    if sorted(counts) != list(range(lo, hi + 1)):
        raise InputError("components must be consecutive counts, e.g. range(1, 16)")
    return lo, hi


def learn(
    demos: Iterable[Demonstration],
    components: Union[int, range, Iterable[int]] = range(1, 16),
    target: Optional[Any] = None,
    **options: Any,
) -> Tuple[Model, LearnReport]:
    """Learns a C-GMR model from demonstrations.

    Fits a Gaussian mixture to the joint (position, velocity) samples for every number of
    components in ``components`` and keeps the best by BIC, conditions it on position,
    builds the demonstration area and computes the stabilising gains. The GIL is released
    while it runs.

    Parameters
    ----------
    demos
        Demonstrations of one motion (``cgmr.Demonstration``), all of one dimension.
    components
        Numbers of components to try: a range of consecutive counts, or one count.
    target
        The target ``x*``; by default the mean of the demonstrations' last points.
    **options
        ``criterion`` (``"bic"`` or ``"aic"``), ``subsample`` (train on every n-th
        sample), ``alpha`` (of the demonstration area), ``ball_fraction`` (radius of the
        target ball over the start's distance), ``t_max_factor`` (``t_max`` over the
        longest demonstration), ``rate`` and ``measure`` (``"l1"``, ``"linf"``, ``"l2"``)
        of the gains, ``gamma`` (of the activation law), ``stall`` (stall handling: a
        fraction of the median demonstrated speed), ``seed``, ``n_init``, ``tol``,
        ``reg_covar`` and ``max_iter`` of EM, ``time_based_init``, ``early_stop`` (stop
        the sweep once this many consecutive ``K`` did not improve on the best),
        ``time_scale`` and ``rollout_dt`` (override the scales measured from the
        demonstrations), ``plus`` (C-GMR+: no target ball, ``alpha = 0.01`` and stall
        handling at 5%, so the learned motion is kept to the target with the same
        guarantee; explicit options win). Unset options keep the library's defaults, which are derived
        from the demonstrations' own time scale and sampling (rate ``5 / T``, ``gamma =
        50 / T``, rollout step half the sampling interval). ``report.selection_warning()``
        says when the chosen ``K`` is the largest tried.

    Returns
    -------
    (Model, LearnReport)
    """
    lo, hi = _component_range(components)
    return _cgmr.learn(demos, lo, hi, target, **options)
