"""``GaussianMixture``: a Gaussian mixture fitted by EM, shaped like scikit-learn's.

The same constructor arguments (those that apply to full covariances), the same fitted
attributes (``weights_``, ``means_``, ``covariances_``, ``precisions_``,
``precisions_cholesky_``, ``converged_``, ``n_iter_``, ``lower_bound_``,
``n_features_in_``) and methods (``fit``, ``fit_predict``, ``predict``,
``predict_proba``, ``score_samples``, ``score``, ``bic``, ``aic``, ``sample``,
``get_params``, ``set_params``), computed by the Rust crate ``cgmr-gmm`` with the GIL
released. ``regression(n_inputs)`` gives the plain GMR of the fitted mixture.
"""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

from ._cgmr import Gmr, InputError, _Mixture

__all__ = ["GaussianMixture"]


class NotFittedError(InputError, AttributeError):
    """The mixture is used before ``fit``."""


class GaussianMixture:
    """A Gaussian mixture with full covariances, fitted by EM.

    Parameters
    ----------
    n_components
        Number of components ``K``.
    covariance_type
        Only ``"full"`` is supported.
    tol
        Convergence threshold on the lower bound's gain per iteration.
    reg_covar
        Added to the covariances' diagonals (in the data's units squared, as in
        scikit-learn; relative to each feature's variance with ``standardize=True``).
    max_iter
        EM iterations per initialisation.
    n_init
        Initialisations (k-means++ then Lloyd); the best lower bound wins.
    init_params
        Only ``"kmeans"`` is supported.
    random_state
        Seed of the initialisation (an int). ``None`` means seed 0: fits are deterministic
        (scikit-learn draws a fresh seed instead).
    standardize
        Fit on per-feature standardised data and map the mixture back, so the fit does not
        depend on the data's units (the default of the Rust crate; off here to match
        scikit-learn).
    """

    def __init__(
        self,
        n_components: int = 1,
        *,
        covariance_type: str = "full",
        tol: float = 1e-3,
        reg_covar: float = 1e-6,
        max_iter: int = 100,
        n_init: int = 1,
        init_params: str = "kmeans",
        random_state: Optional[int] = None,
        standardize: bool = False,
    ) -> None:
        self.n_components = n_components
        self.covariance_type = covariance_type
        self.tol = tol
        self.reg_covar = reg_covar
        self.max_iter = max_iter
        self.n_init = n_init
        self.init_params = init_params
        self.random_state = random_state
        self.standardize = standardize

    # scikit-learn's estimator protocol.
    _PARAMS = (
        "n_components",
        "covariance_type",
        "tol",
        "reg_covar",
        "max_iter",
        "n_init",
        "init_params",
        "random_state",
        "standardize",
    )

    def get_params(self, deep: bool = True) -> Dict[str, Any]:
        """The constructor arguments."""
        return {name: getattr(self, name) for name in self._PARAMS}

    def set_params(self, **params: Any) -> "GaussianMixture":
        """Sets constructor arguments; returns ``self``."""
        for name, value in params.items():
            if name not in self._PARAMS:
                raise InputError(f"GaussianMixture has no parameter {name!r}")
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        changed = ", ".join(
            f"{name}={getattr(self, name)!r}"
            for name in self._PARAMS
            if getattr(self, name) != _DEFAULTS[name]
        )
        return f"GaussianMixture({changed})"

    def _seed(self) -> int:
        if self.random_state is None:
            return 0
        if isinstance(self.random_state, (bool, np.bool_)) or not isinstance(
            self.random_state, (int, np.integer)
        ):
            raise InputError("random_state must be an int or None")
        if self.random_state < 0:
            raise InputError(f"random_state is {self.random_state}, expected >= 0")
        return int(self.random_state)

    def fit(self, X: Any, y: Any = None) -> "GaussianMixture":
        """Fits the mixture to the rows of ``X`` (``n x d``); returns ``self``."""
        if self.covariance_type != "full":
            raise InputError(
                f"covariance_type is {self.covariance_type!r}; only 'full' is supported"
            )
        if self.init_params != "kmeans":
            raise InputError(f"init_params is {self.init_params!r}; only 'kmeans' is supported")
        for name in ("n_components", "max_iter", "n_init"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"{name} is {value!r}, expected an int >= 1")
        mixture, report = _Mixture.fit(
            X,
            int(self.n_components),
            tol=float(self.tol),
            reg_covar=float(self.reg_covar),
            max_iter=int(self.max_iter),
            n_init=int(self.n_init),
            seed=self._seed(),
            standardize=bool(self.standardize),
        )
        self._set_mixture(mixture)
        self.converged_ = bool(report["converged"])
        self.n_iter_ = int(report["n_iter"])
        self.lower_bound_ = float(report["lower_bound"])
        return self

    def _set_mixture(self, mixture: _Mixture) -> None:
        self._mixture = mixture
        self.weights_ = mixture.weights
        self.means_ = mixture.means
        self.covariances_ = mixture.covariances
        self.n_features_in_ = mixture.dim
        # scikit-learn's conventions: precision = P P^T with P = inv(cholesky(cov))^T.
        lower = np.linalg.cholesky(self.covariances_)
        identity = np.broadcast_to(np.eye(mixture.dim), lower.shape)
        self.precisions_cholesky_ = np.swapaxes(np.linalg.solve(lower, identity), 1, 2)
        self.precisions_ = self.precisions_cholesky_ @ np.swapaxes(self.precisions_cholesky_, 1, 2)

    @classmethod
    def from_parameters(cls, weights: Any, means: Any, covariances: Any) -> "GaussianMixture":
        """A fitted mixture from its parameters (validated: weights summing to 1, symmetric
        positive-definite covariances)."""
        mixture = _Mixture(weights, means, covariances)
        gm = cls(n_components=mixture.n_components)
        gm._set_mixture(mixture)
        gm.converged_, gm.n_iter_, gm.lower_bound_ = True, 0, float("nan")
        return gm

    def _fitted(self) -> _Mixture:
        mixture = getattr(self, "_mixture", None)
        if mixture is None:
            raise NotFittedError("this GaussianMixture is not fitted yet: call fit(X) first")
        return mixture

    def fit_predict(self, X: Any, y: Any = None) -> np.ndarray:
        """``fit(X)`` then ``predict(X)``."""
        return self.fit(X).predict(X)

    def score_samples(self, X: Any) -> np.ndarray:
        """Log-density of the mixture at each row of ``X``."""
        return self._fitted().score_samples(X)

    def score(self, X: Any, y: Any = None) -> float:
        """Mean log-likelihood per sample of ``X``."""
        return float(np.mean(self.score_samples(X)))

    def predict_proba(self, X: Any) -> np.ndarray:
        """Posterior probability of each component for each row of ``X`` (``n x K``)."""
        return self._fitted().predict_proba(X)

    def predict(self, X: Any) -> np.ndarray:
        """The most probable component of each row of ``X``."""
        return np.argmax(self.predict_proba(X), axis=1)

    def _n_parameters(self) -> int:
        return int(self._fitted().n_parameters)

    def bic(self, X: Any) -> float:
        """Bayesian information criterion on ``X``: ``-2 n l + p ln n`` (lower is better)."""
        n = np.shape(X)[0]
        return -2.0 * self.score(X) * n + self._n_parameters() * np.log(n)

    def aic(self, X: Any) -> float:
        """Akaike information criterion on ``X``: ``-2 n l + 2 p`` (lower is better)."""
        n = np.shape(X)[0]
        return -2.0 * self.score(X) * n + 2.0 * self._n_parameters()

    def sample(self, n_samples: int = 1) -> "tuple[np.ndarray, np.ndarray]":
        """Draws ``n_samples`` points: ``(X, labels)``, seeded by ``random_state``."""
        self._fitted()
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
            raise InputError(f"n_samples is {n_samples!r}, expected an int >= 1")
        rng = np.random.default_rng(self._seed())
        counts = rng.multinomial(n_samples, self.weights_)
        X = np.vstack(
            [
                rng.multivariate_normal(mean, cov, int(count))
                for mean, cov, count in zip(self.means_, self.covariances_, counts)
            ]
        )
        labels = np.repeat(np.arange(len(counts)), counts)
        return X, labels

    def regression(self, n_inputs: int) -> Gmr:
        """Gaussian mixture regression of the last features given the first ``n_inputs``."""
        return self._fitted().regression(n_inputs)


_DEFAULTS = GaussianMixture().get_params()
