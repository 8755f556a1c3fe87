#!/usr/bin/env python3
"""scikit-learn's side of `cargo xtask peer-gmm`, as a line server.

The xtask starts this script once and sends one JSON request per line on stdin; each gets
one JSON line on stdout. So the two sides can be timed motion by motion, in alternating
order, without paying Python's start-up and imports per sweep.

Requests:
  {"op": "versions"}
      -> {"python": ..., "sklearn": ..., "numpy": ...}
  {"op": "sweep", "rows": [[...], ...], "seed": S, "settings": {...}}
      -> one BIC sweep over K = k_min..k_max with `sklearn.mixture.GaussianMixture`
         (full covariances, the given tol, reg_covar, max_iter, n_init, k-means
         initialisation, random_state = S):
         {"wall_s": ..., "cpu_s": ..., "mean_log_likelihood": [per K], "bic": [per K],
          "iterations": [per K], "converged": [per K], "chosen_k": K}
         wall_s is time.perf_counter, cpu_s time.process_time, both around the sweep only.
  {"op": "quit"}

Exit status 3 means scikit-learn (or NumPy) is not installed.
"""

import json
import sys
import time
import warnings


def main() -> int:
    try:
        import numpy as np
        import sklearn
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.mixture import GaussianMixture
    except ImportError as err:
        print(f"scikit-learn is not available ({err})", file=sys.stderr)
        return 3
    # Non-converged fits are reported in the output; the warning would only clutter stderr.
    warnings.simplefilter("ignore", ConvergenceWarning)

    def sweep(x, seed, settings):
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

    for line in sys.stdin:
        request = json.loads(line)
        op = request["op"]
        if op == "quit":
            break
        if op == "versions":
            reply = {
                "python": sys.version.split()[0],
                "sklearn": sklearn.__version__,
                "numpy": np.__version__,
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
        else:
            print(f"unknown request {op!r}", file=sys.stderr)
            return 2
        json.dump(reply, sys.stdout)
        sys.stdout.write("\n")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
