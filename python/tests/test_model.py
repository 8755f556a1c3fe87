"""Learning, rollouts, the controller loop, batched velocities, steering, files."""

import pickle

import numpy as np
import pytest

import cgmr
from conftest import curved_demos


def test_learn_reports_the_sweep(learned):
    model, report = learned
    assert [s["n_components"] for s in report.scores] == [1, 2, 3, 4]
    chosen = min(report.scores, key=lambda s: s["bic"])
    assert report.n_components == chosen["n_components"] == model.n_components
    assert report.n_samples == 3 * 120
    assert report.certified_rate >= 1.0 - 1e-9  # the default rate, up to rounding of the measure
    assert set(report.timings) == {"selection", "regression", "area", "gains", "total"}
    np.testing.assert_allclose(model.target, [0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("start", [[10.0, 5.0], [-300.0, 800.0], [40.0, -60.0]])
def test_rollouts_converge_from_near_and_far(learned, start):
    model, _ = learned
    rollout = model.rollout(start)
    times, positions, omega, region = rollout
    assert rollout.converged and rollout.outcome == "converged"
    assert len(rollout) == len(times) == positions.shape[0] == len(omega) == len(region)
    distance = np.linalg.norm(positions[-1] - model.target)
    assert distance <= rollout.tolerance
    assert np.all((0.0 <= omega) & (omega <= 1.0))
    assert set(np.unique(region)) <= {0, 1, 2}
    np.testing.assert_array_equal(positions[0], start)


def test_controller_loop_converges_like_the_rollout(learned):
    model, _ = learned
    start = np.array([10.0, 5.0])
    dt = 0.002
    rollout = model.rollout(start, dt)
    controller = model.controller(start)
    x = start.copy()
    velocity = np.empty(2)
    for step in range(len(rollout) - 1):
        controller.step(x, dt, out=velocity)
        x = x + dt * velocity  # explicit Euler, as the rollout integrates
    # The rollout is this very loop (one tick per step while dt <= max_stable_dt).
    assert dt <= model.max_stable_dt
    np.testing.assert_array_equal(x, rollout.positions[-1])
    assert np.linalg.norm(x - model.target) <= rollout.tolerance
    assert controller.time == pytest.approx((len(rollout) - 1) * dt, rel=1e-12)


def test_a_controller_started_far_away_reaches_the_target(learned):
    model, _ = learned
    controller = model.controller([-200.0, 150.0])
    x = np.array([-200.0, 150.0])
    for _ in range(20000):
        x = x + 0.002 * controller.step(x, 0.002)
    assert controller.switched
    assert np.linalg.norm(x - model.target) < 1e-3 * np.linalg.norm([-200.0, 150.0])


def test_controller_rejects_bad_states_and_steps(learned):
    model, _ = learned
    controller = model.controller([10.0, 5.0])
    with pytest.raises(cgmr.InputError, match="coordinates"):
        controller.step([1.0, 2.0, 3.0], 0.01)
    with pytest.raises(cgmr.InputError, match="non-finite"):
        controller.step([np.inf, 0.0], 0.01)
    with pytest.raises(cgmr.InputError, match="dt"):
        controller.step([1.0, 0.0], -0.01)
    with pytest.raises(cgmr.InputError, match="out"):
        controller.step([1.0, 0.0], 0.01, out=np.empty(3))
    # A failed step changes nothing.
    assert controller.time == 0.0


def test_batched_velocities_match_the_controller_and_the_gmr(learned):
    model, _ = learned
    X = np.random.default_rng(1).uniform(-20, 20, size=(500, 2))
    contracted = model.velocity(X, 1.0)
    plain = model.velocity(X, 0.0)
    np.testing.assert_array_equal(plain, model.gmr.predict(X))
    # omega = 1 everywhere once the controller is switched on: after t_max, a step of the
    # controller commands exactly the contracted field.
    controller = model.controller(X[0])
    for _ in range(int(np.ceil(model.t_max / 0.5)) + 1):
        controller.step(X[0], 0.5)
    assert controller.switched
    for x, v in zip(X[:50], contracted[:50]):
        np.testing.assert_array_equal(controller.step(x, 0.5), v)
    # The steady state omega = c(x): 0 inside the demonstration area, 1 elsewhere.
    regions = model.regions(X)
    steady = model.velocity(X)
    inside = regions == 0
    assert inside.any() and (~inside).any()
    np.testing.assert_array_equal(steady[inside], plain[inside])
    np.testing.assert_array_equal(steady[~inside], contracted[~inside])
    np.testing.assert_array_equal(model.velocity(X[3]), steady[3])


def test_with_target_steers_elsewhere(learned):
    model, _ = learned
    moved = model.with_target([2.0, -1.0])
    np.testing.assert_array_equal(moved.target, [2.0, -1.0])
    rollout = moved.rollout([10.0, 5.0])
    assert rollout.converged
    assert np.linalg.norm(rollout.positions[-1] - [2.0, -1.0]) <= rollout.tolerance
    with pytest.raises(cgmr.InputError):
        model.with_target([1.0])
    with pytest.raises(cgmr.InputError):
        model.with_target([np.nan, 0.0])


def test_save_load_and_pickle_round_trips_are_bit_identical(learned, tmp_path):
    model, _ = learned
    path = tmp_path / "model.cgmr"
    model.save(path)
    assert path.read_bytes() == model.to_bytes()
    loaded = cgmr.load(path)
    assert loaded == model
    assert loaded.to_bytes() == model.to_bytes()
    assert pickle.loads(pickle.dumps(model)) == model
    np.testing.assert_array_equal(loaded.rollout([10.0, 5.0]).positions, model.rollout([10.0, 5.0]).positions)


def test_hostile_model_files_raise_typed_errors(learned, tmp_path):
    model, _ = learned
    good = model.to_bytes()
    for bad in [b"", b"not a model", good[: len(good) // 2], good + b"\0", good[:-1]]:
        with pytest.raises(cgmr.InputError):
            cgmr.Model.from_bytes(bad)
    # Flipping bytes of the payload never crashes; it fails typed or gives a valid model.
    rng = np.random.default_rng(7)
    for _ in range(200):
        corrupt = bytearray(good)
        corrupt[rng.integers(16, len(good))] ^= 1 << int(rng.integers(0, 8))
        try:
            cgmr.Model.from_bytes(bytes(corrupt))
        except cgmr.InputError:
            pass
    with pytest.raises(cgmr.FileError):
        cgmr.load(tmp_path / "missing.cgmr")
    with pytest.raises(cgmr.FileError):
        model.save(tmp_path / "no-such-folder" / "model.cgmr")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(components=range(0, 3)), "components"),
        (dict(components=[1, 3]), "consecutive"),
        (dict(components=True), "bool"),
        (dict(components=range(1, 500)), "samples"),
        (dict(criterion="mdl"), "criterion"),
        (dict(measure="l3"), "measure"),
        (dict(alpha=0.0), "alpha"),
        (dict(gamma=-1.0), "gamma"),
        (dict(rate=np.nan), "rate"),
        (dict(subsample=0), "subsample"),
        (dict(target=[1.0, 2.0, 3.0]), "target"),
        (dict(target=[np.inf, 0.0]), "target"),
        (dict(reg_covar=-1.0), "reg_covar"),
    ],
)
def test_bad_learning_settings_raise_input_errors(demos, kwargs, message):
    with pytest.raises(cgmr.InputError, match=message):
        cgmr.learn(demos, **kwargs)


def test_unknown_learning_options_are_type_errors(demos):
    with pytest.raises(TypeError):
        cgmr.learn(demos, components=2, no_such_option=1)


def test_bad_rollout_settings_raise_input_errors(learned):
    model, _ = learned
    for kwargs in [dict(dt=0.0), dict(dt=np.inf), dict(integrator="rk5"), dict(max_time=-1.0), dict(keep_every=0), dict(tolerance=0.0)]:
        with pytest.raises(cgmr.InputError):
            model.rollout([10.0, 5.0], **kwargs)
    with pytest.raises(cgmr.InputError, match="budget"):
        model.rollout([10.0, 5.0], dt=1e-9)
    with pytest.raises(cgmr.InputError, match="coordinates"):
        model.rollout([10.0, 5.0, 1.0])
    with pytest.raises(cgmr.InputError, match="columns"):
        model.velocity(np.zeros((3, 3)))
    with pytest.raises(cgmr.InputError, match="non-finite"):
        model.velocity([[np.nan, 1.0]])


def test_rk4_and_thinning(learned):
    model, _ = learned
    full = model.rollout([10.0, 5.0], 0.01, integrator="rk4")
    thin = model.rollout([10.0, 5.0], 0.01, integrator="rk4", keep_every=10)
    assert full.converged and thin.converged
    np.testing.assert_array_equal(thin.positions[:-1], full.positions[::10][: len(thin) - 1])
    np.testing.assert_array_equal(thin.positions[-1], full.positions[-1])


def test_learning_does_not_depend_on_units():
    # The same motion in millimetres and in metres: the same choices, scaled fields.
    small = curved_demos(scale=1e-3)
    large = curved_demos(scale=1.0)
    model_small, report_small = cgmr.learn(small, components=range(1, 4))
    model_large, report_large = cgmr.learn(large, components=range(1, 4))
    assert report_small.n_components == report_large.n_components
    X = np.random.default_rng(3).uniform(-5, 5, size=(50, 2))
    # EM runs on standardised data, so both fits are the same up to rounding (1e-9
    # relative to the field's magnitude covers the few EM iterations' rounding).
    v_small = model_small.gmr.predict(X * 1e-3) * 1e3
    v_large = model_large.gmr.predict(X)
    np.testing.assert_allclose(v_small, v_large, rtol=0, atol=1e-9 * np.abs(v_large).max())


def test_velocity_rejects_an_omega_outside_0_1(learned):
    model, _ = learned
    for omega in [-0.1, 1.5, np.nan]:
        with pytest.raises(cgmr.InputError, match="omega"):
            model.velocity([[1.0, 2.0]], omega)


def test_the_package_docstring_example_runs():
    import doctest

    failures, tried = doctest.testmod(cgmr, verbose=False)
    assert tried > 0 and failures == 0


def test_defaults_come_from_the_demonstrations_and_selection_is_reported():
    # 2 s demonstrations sampled at 2 s / 119: the default step is half the interval and
    # the rate 5 / T with T = 2 s (the library's rules).
    demos = curved_demos()
    model, report = cgmr.learn(demos, components=range(1, 3))
    assert model.rollout_dt == pytest.approx(1.0 / 119, rel=1e-12)
    assert model.time_scale == pytest.approx(2.0, rel=1e-12)
    assert report.rate == pytest.approx(2.5, rel=1e-12)
    rollout = model.rollout(demos[0].x[0])
    assert rollout.times[1] == pytest.approx(model.rollout_dt, rel=1e-12)
    # A range of two K on a curved motion: BIC takes the larger, and says so.
    assert report.largest_tried == 2
    assert report.best_is_largest_tried == (report.n_components == 2)
    assert (report.selection_warning() is not None) == report.best_is_largest_tried
    assert not report.stopped_early
    # Stopping early with patience 1 on a wide range fits fewer K than the range holds.
    _, early = cgmr.learn(demos, components=range(1, 16), early_stop=1, subsample=4)
    assert early.stopped_early == (early.largest_tried < 15)
    assert len(early.scores) == early.largest_tried


def test_plus_keeps_the_learned_field_to_the_target_and_converges(demos):
    paper, _ = cgmr.learn(demos, components=range(1, 5))
    plus, _ = cgmr.learn(demos, components=range(1, 5), plus=True)
    start = demos[0].start
    # Demonstration samples near the target: in B_r for the paper's activation, in the
    # demonstrated area (the learned field) for C-GMR+, which has no target ball.
    near = demos[0].x[-10:-1]
    assert (paper.regions(near, start=start) == 1).any()
    assert (plus.regions(near, start=start) != 1).all()
    inside = plus.regions(near, start=start) == 0
    np.testing.assert_array_equal(
        plus.velocity(near[inside], start=start), plus.gmr.predict(near[inside])
    )
    # An explicit setting wins over the preset.
    wide, _ = cgmr.learn(demos, components=range(1, 5), plus=True, ball_fraction=0.15)
    assert (wide.regions(near, start=start) == 1).any()
    for start in (demos[1].start, np.array([60.0, -40.0])):
        rollout = plus.rollout(start)
        assert rollout.converged
        assert np.linalg.norm(rollout.positions[-1] - plus.target) <= rollout.tolerance
        assert ((0.0 <= rollout.omega) & (rollout.omega <= 1.0)).all()
