"""The metrics, on cases whose values are known exactly."""

import numpy as np
import pytest

import cgmr


def test_dtw_distance_and_area_of_two_parallel_segments():
    lower = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    upper = np.array([[0.0, 1.0], [0.0, 1.0], [1.0, 1.0], [2.0, 1.0]])
    # Four matched pairs, each one unit apart.
    assert cgmr.dtw_distance(lower, upper) == 4.0
    # The area between them is length x gap = 2 (a sum of triangle areas: rounding only).
    assert cgmr.dtw_area(lower, upper) == pytest.approx(2.0, abs=1e-12)
    assert cgmr.dtw_distance(lower, lower) == 0.0


def test_swept_error_area_compares_at_equal_times():
    demo_t = [0.0, 1.0, 2.0]
    demo_x = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]
    # One unit above the demonstration, on time: area 2.
    assert cgmr.swept_error_area(demo_t, demo_x, [0.0, 2.0], [[0.0, 1.0], [2.0, 1.0]]) == pytest.approx(
        2.0, abs=1e-12
    )


def test_velocity_error_is_the_root_mean_square_difference():
    demo = np.array([[1.0, 0.0], [0.0, 1.0]])
    predicted = np.array([[1.0, 3.0], [4.0, 1.0]])
    assert cgmr.velocity_error(demo, predicted) == pytest.approx(np.sqrt((9 + 16) / 2), rel=1e-15)


def test_metric_inputs_are_checked():
    with pytest.raises(cgmr.InputError, match="dimension"):
        cgmr.dtw_distance(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(cgmr.InputError):
        cgmr.dtw_area(np.zeros((0, 2)), np.zeros((3, 2)))
    with pytest.raises(cgmr.InputError):
        cgmr.dtw_distance([[np.nan, 0.0]], [[0.0, 0.0]])
    with pytest.raises(cgmr.InputError):
        cgmr.swept_error_area([0.0, 1.0], np.zeros((3, 2)), [0.0], np.zeros((1, 2)))
    with pytest.raises(cgmr.InputError, match="shape"):
        cgmr.velocity_error(np.zeros((3, 2)), np.zeros((2, 2)))
