"""``cgmr.GaussianMixture`` against scikit-learn's ``GaussianMixture`` on generated data,
and the plain GMR against its closed form."""

import itertools

import numpy as np
import pytest

import cgmr

sklearn_mixture = pytest.importorskip("sklearn.mixture")

MEANS = np.array([[0.0, 0.0, 0.0], [8.0, 1.0, -2.0], [-3.0, 9.0, 4.0]])


def blobs(n_per=400, seed=0):
    rng = np.random.default_rng(seed)
    parts = []
    for k, mean in enumerate(MEANS):
        a = rng.normal(size=(3, 3)) * 0.6 + np.eye(3) * (0.5 + 0.3 * k)
        parts.append(rng.normal(size=(n_per * (k + 1), 3)) @ a.T + mean)
    return np.vstack(parts)


def matched(ours, theirs):
    """The permutation of our components closest to scikit-learn's."""
    best = min(
        itertools.permutations(range(len(ours))),
        key=lambda p: np.abs(ours[list(p)] - theirs).sum(),
    )
    return list(best)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fits_match_scikit_learn(seed):
    X = blobs(seed=seed)
    # Five k-means starts each: one start of either can land in a poor local optimum (two
    # blobs merged); the best of five finds the blobs on this data.
    ours = cgmr.GaussianMixture(3, n_init=5, random_state=seed).fit(X)
    theirs = sklearn_mixture.GaussianMixture(
        3, covariance_type="full", n_init=5, random_state=seed
    ).fit(X)
    assert ours.converged_ and theirs.converged_
    order = matched(ours.means_, theirs.means_)
    # Both are EM from k-means starts on well-separated blobs, stopped at tol = 1e-3 of the
    # mean log-likelihood: they reach the same optimum up to the last iterations' progress,
    # which moves the parameters by far less than 1e-2 of their spread (unit scale here),
    # and the mean log-likelihood by less than tol.
    np.testing.assert_allclose(ours.means_[order], theirs.means_, atol=1e-2)
    np.testing.assert_allclose(ours.weights_[order], theirs.weights_, atol=1e-3)
    np.testing.assert_allclose(ours.covariances_[order], theirs.covariances_, atol=1e-2)
    assert abs(ours.score(X) - theirs.score(X)) < 1e-3
    # Per-sample densities then agree to ~1e-2 nats (the parameter differences above, times
    # a Mahalanobis term of order 10 at the blobs' edges).
    np.testing.assert_allclose(ours.score_samples(X), theirs.score_samples(X), atol=5e-2)
    assert np.mean(ours.predict(X) == np.array(order)[theirs.predict(X)] ) > 0.99
    # BIC/AIC use the same parameter count: the difference is the likelihood's alone.
    n = len(X)
    assert abs(ours.bic(X) - theirs.bic(X)) < 2 * n * 1e-3
    assert abs(ours.aic(X) - theirs.aic(X)) < 2 * n * 1e-3


def test_scores_of_given_parameters_equal_scikit_learns_to_rounding():
    X = blobs()
    theirs = sklearn_mixture.GaussianMixture(3, random_state=0).fit(X)
    ours = cgmr.GaussianMixture.from_parameters(theirs.weights_, theirs.means_, theirs.covariances_)
    # Same parameters, two implementations of the same log-sum-exp: they differ by rounding
    # of terms of magnitude ~10 nats (1e-12 relative to those terms).
    np.testing.assert_allclose(ours.score_samples(X), theirs.score_samples(X), rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.predict_proba(X), theirs.predict_proba(X), rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.precisions_, theirs.precisions_, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(
        ours.precisions_cholesky_, theirs.precisions_cholesky_, rtol=1e-10, atol=1e-12
    )
    assert abs(ours.bic(X) - theirs.bic(X)) < 1e-8 * abs(theirs.bic(X))


def test_mixture_api_errors_and_shape():
    X = blobs(n_per=50)
    gm = cgmr.GaussianMixture(2)
    with pytest.raises(cgmr.InputError, match="not fitted"):
        gm.predict(X)
    with pytest.raises(cgmr.InputError, match="full"):
        cgmr.GaussianMixture(2, covariance_type="diag").fit(X)
    with pytest.raises(cgmr.InputError):
        cgmr.GaussianMixture(0).fit(X)
    with pytest.raises(cgmr.InputError, match="samples"):
        cgmr.GaussianMixture(5).fit(X[:3])
    with pytest.raises(cgmr.InputError):
        cgmr.GaussianMixture(2).fit(np.full((10, 2), np.nan))
    gm.fit(X)
    with pytest.raises(cgmr.InputError, match="features"):
        gm.score(X[:, :2])
    assert gm.fit_predict(X).shape == (len(X),)
    assert gm.predict_proba(X).shape == (len(X), 2)
    np.testing.assert_allclose(gm.predict_proba(X).sum(axis=1), 1.0, rtol=1e-12)
    sample, labels = gm.sample(100)
    assert sample.shape == (100, 3) and labels.shape == (100,)
    assert gm.get_params()["n_components"] == 2
    assert gm.set_params(n_components=3) is gm and gm.n_components == 3
    with pytest.raises(cgmr.InputError):
        gm.set_params(no_such=1)
    with pytest.raises(cgmr.InputError):
        cgmr.GaussianMixture.from_parameters([0.5, 0.6], [[0.0], [1.0]], [[[1.0]], [[1.0]]])


def test_fits_are_deterministic_and_standardize_makes_them_unit_free():
    X = blobs()
    a = cgmr.GaussianMixture(3, random_state=4).fit(X)
    b = cgmr.GaussianMixture(3, random_state=4).fit(X)
    np.testing.assert_array_equal(a.means_, b.means_)
    small = cgmr.GaussianMixture(3, standardize=True).fit(X * 1e-6)
    large = cgmr.GaussianMixture(3, standardize=True).fit(X)
    # Standardised, the fit sees the same numbers up to rounding of the scaling (1e-9 of the
    # data's spread covers it through a few dozen EM iterations).
    np.testing.assert_allclose(small.means_ * 1e6, large.means_, atol=1e-9 * np.abs(X).max())


def test_gmr_is_the_conditional_mean():
    # One component: the regression is the linear conditional mean
    # E[y | x] = mu_y + S_yx S_xx^-1 (x - mu_x).
    mean = np.array([1.0, -2.0, 0.5])
    cov = np.array([[2.0, 0.3, 0.8], [0.3, 1.0, -0.2], [0.8, -0.2, 1.5]])
    gm = cgmr.GaussianMixture.from_parameters([1.0], [mean], [cov])
    gmr = gm.regression(2)
    assert (gmr.n_inputs, gmr.n_outputs, gmr.n_components) == (2, 1, 1)
    X = np.random.default_rng(0).normal(size=(20, 2))
    expected = mean[2] + (X - mean[:2]) @ np.linalg.solve(cov[:2, :2], cov[:2, 2])
    # A 2x2 solve of a well-conditioned matrix (condition number ~2): rounding ~1e-15.
    np.testing.assert_allclose(gmr.predict(X)[:, 0], expected, rtol=0, atol=1e-12)
    with pytest.raises(cgmr.InputError):
        gm.regression(3)
    with pytest.raises(cgmr.InputError, match="columns"):
        gmr.predict(np.zeros((2, 3)))
