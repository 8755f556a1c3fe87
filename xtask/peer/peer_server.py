#!/usr/bin/env python3
"""The Python peers of `cargo xtask peer-gmm` and `cargo xtask peers`, as a line server.

The xtask starts this script once and sends one JSON request per line on stdin; each gets
one JSON line on stdout. So the sides can be timed interleaved, in alternating order,
without paying Python's start-up and imports per measurement. A request that fails gets
`{"error": "<one line>"}`; the server goes on.

Requests:
  {"op": "versions"}
      -> {"python": ..., "numpy": ..., "sklearn": ... or null, "gmr": ... or null}
  {"op": "sweep", "rows": [[...], ...], "seed": S, "settings": {...}}
      -> one BIC sweep over K = k_min..k_max with `sklearn.mixture.GaussianMixture`
         (full covariances, the given tol, reg_covar, max_iter, n_init, k-means
         initialisation, random_state = S):
         {"wall_s": ..., "cpu_s": ..., "mean_log_likelihood": [per K], "bic": [per K],
          "iterations": [per K], "converged": [per K], "chosen_k": K}
         wall_s is time.perf_counter, cpu_s time.process_time, both around the sweep only.
  {"op": "gmr_model", "weights": [K], "means": [K][d], "covariances": [K][d][d],
   "input_dim": m}
      -> {"ok": true}: the mixture both GMR peers predict from (the `gmr` package's
         `GMM(...)`, and the NumPy arrays of `NumpyGmr`), conditioned on the first m dims.
  {"op": "gmr_points", "x": [[...], ...]}
      -> {"n": N}: the points the predictions below use.
  {"op": "predict", "impl": "gmr" | "numpy", "mode": "batch" | "single", "count": C,
   "return_outputs": bool}
      -> {"wall_s", "cpu_s", "calls", "y": [[...], ...] or null}: "batch" predicts the first
         C points in one call, "single" calls the predictor C times with one point each (what
         a control loop does); the times cover the calls only.
  {"op": "quit"}

Exit status 3 means NumPy is not installed (scikit-learn and gmr are imported on first use).
"""

import json
import sys
import time
import warnings


def main() -> int:
    try:
        import numpy as np
    except ImportError as err:
        print(f"NumPy is not available ({err})", file=sys.stderr)
        return 3

    def version_of(module):
        try:
            return __import__(module).__version__
        except ImportError:
            return None

    def sweep(x, seed, settings):
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.mixture import GaussianMixture

        # Non-converged fits are reported in the output; the warning would only clutter stderr.
        warnings.simplefilter("ignore", ConvergenceWarning)
        fits = []
        for k in range(settings["k_min"], settings["k_max"] + 1):
            gm = GaussianMixture(
                n_components=k,
                covariance_type="full",
                tol=settings["tol"],
                reg_covar=settings["reg_covar"],
                max_iter=settings["max_iter"],
                n_init=settings["n_init"],
                init_params="kmeans",
                random_state=seed,
            ).fit(x)
            fits.append((k, gm.score(x), gm.bic(x), int(gm.n_iter_), bool(gm.converged_)))
        return fits

    class NumpyGmr:
        """Vectorised GMR in plain NumPy: responsibilities in log space, affine maps."""

        def __init__(self, weights, means, covariances, m):
            self.mx = means[:, :m]
            sxx = covariances[:, :m, :m]
            syx = covariances[:, m:, :m]
            chol = np.linalg.cholesky(sxx)
            self.linv = np.linalg.inv(chol)
            log_det = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
            self.const = np.log(weights) - 0.5 * (m * np.log(2.0 * np.pi) + log_det)
            self.a = syx @ np.linalg.inv(sxx)
            self.b = means[:, m:] - np.einsum("koi,ki->ko", self.a, self.mx)

        def predict(self, x):
            diff = x[:, None, :] - self.mx[None, :, :]
            z = np.einsum("kij,nkj->nki", self.linv, diff)
            logp = self.const[None, :] - 0.5 * np.einsum("nki,nki->nk", z, z)
            top = logp.max(axis=1, keepdims=True)
            h = np.exp(logp - top)
            h /= h.sum(axis=1, keepdims=True)
            y = np.einsum("koi,ni->nko", self.a, x) + self.b[None, :, :]
            return np.einsum("nk,nko->no", h, y)

    state = {}

    def predict(request):
        impl, mode, count = request["impl"], request["mode"], int(request["count"])
        x = state["x"][:count]
        m = state["input_dim"]
        if impl == "gmr":
            if "gmr" not in state:
                raise RuntimeError("the gmr package is not installed")
            model, indices = state["gmr"], np.arange(m)
            call = lambda points: model.predict(indices, points)  # noqa: E731
        elif impl == "numpy":
            call = state["numpy"].predict
        else:
            raise ValueError(f"unknown impl {impl!r}")
        if mode == "batch":
            wall, cpu = time.perf_counter(), time.process_time()
            y = call(x)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            calls = 1
        elif mode == "single":
            rows = [x[i : i + 1] for i in range(len(x))]
            out = []
            wall, cpu = time.perf_counter(), time.process_time()
            for row in rows:
                out.append(call(row))
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            y = np.concatenate(out) if out else np.empty((0, 0))
            calls = len(rows)
        else:
            raise ValueError(f"unknown mode {mode!r}")
        return {
            "wall_s": wall,
            "cpu_s": cpu,
            "calls": calls,
            "y": y.tolist() if request.get("return_outputs") else None,
        }

    for line in sys.stdin:
        try:
            request = json.loads(line)
            op = request["op"]
            if op == "quit":
                break
            if op == "versions":
                reply = {
                    "python": sys.version.split()[0],
                    "numpy": np.__version__,
                    "sklearn": version_of("sklearn"),
                    "gmr": version_of("gmr"),
                }
            elif op == "sweep":
                x = np.asarray(request["rows"], dtype=np.float64)
                wall, cpu = time.perf_counter(), time.process_time()
                fits = sweep(x, request["seed"], request["settings"])
                wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
                reply = {
                    "wall_s": wall,
                    "cpu_s": cpu,
                    "mean_log_likelihood": [fit[1] for fit in fits],
                    "bic": [fit[2] for fit in fits],
                    "iterations": [fit[3] for fit in fits],
                    "converged": [fit[4] for fit in fits],
                    "chosen_k": min(fits, key=lambda fit: fit[2])[0],
                }
            elif op == "gmr_model":
                weights = np.asarray(request["weights"], dtype=np.float64)
                means = np.asarray(request["means"], dtype=np.float64)
                covariances = np.asarray(request["covariances"], dtype=np.float64)
                m = int(request["input_dim"])
                state["input_dim"] = m
                state["numpy"] = NumpyGmr(weights, means, covariances, m)
                try:
                    from gmr import GMM

                    state["gmr"] = GMM(
                        n_components=len(weights),
                        priors=weights,
                        means=means,
                        covariances=covariances,
                    )
                except ImportError:
                    state.pop("gmr", None)
                reply = {"ok": True}
            elif op == "gmr_points":
                state["x"] = np.asarray(request["x"], dtype=np.float64)
                reply = {"n": len(state["x"])}
            elif op == "predict":
                reply = predict(request)
            else:
                reply = {"error": f"unknown request {op!r}"}
        except Exception as err:  # one line back to the xtask, and carry on
            message = f"{type(err).__name__}: {err}".splitlines()[0]
            reply = {"error": message[:300]}
        json.dump(reply, sys.stdout)
        sys.stdout.write("\n")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
