"""Learn a motion from a CSV file of demonstrations, save the model, plot it as a PNG.

    python python/examples/learn_from_csv.py [demos.csv] [--out figure.png]

The CSV has the header ``demo,t,x1,x2[,v1,v2]`` (one row per sample; the ``cgmr`` command
line reads the same format). Without a file, three made-up demonstrations are written to
``demos.csv`` first. Needs matplotlib (``pip install matplotlib``).
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # write files; no window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cgmr  # noqa: E402


def made_up_demonstrations(path: Path) -> None:
    demos = cgmr.synthetic("s_curve", demos=3, samples=200, dt=0.01, scale=10.0)
    cgmr.write_csv(demos, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", nargs="?", type=Path)
    parser.add_argument("--out", type=Path, default=Path("cgmr-field.png"))
    args = parser.parse_args()
    if args.csv is None:
        args.csv = Path("demos.csv")
        made_up_demonstrations(args.csv)
        print(f"wrote made-up demonstrations to {args.csv}")

    demos = cgmr.read_csv(args.csv)
    if demos[0].dim != 2:
        raise SystemExit("this example plots 2-D motions")
    model, report = cgmr.learn(demos)
    print(report)
    model.save(args.csv.with_suffix(".cgmr"))
    print(f"saved {args.csv.with_suffix('.cgmr')} (loads with cgmr.load or `cgmr inspect`)")

    # The field and its regions over the demonstrations' box, grown by half on each side.
    points = np.vstack([d.x for d in demos])
    low, high = points.min(axis=0), points.max(axis=0)
    pad = 0.5 * (high - low)
    xs = np.linspace(low[0] - pad[0], high[0] + pad[0], 120)
    ys = np.linspace(low[1] - pad[1], high[1] + pad[1], 120)
    grid = np.array(np.meshgrid(xs, ys)).reshape(2, -1).T
    velocity = model.velocity(grid).reshape(len(ys), len(xs), 2)
    regions = model.regions(grid).reshape(len(ys), len(xs))

    fig, ax = plt.subplots(figsize=(7, 5.5))
    ax.contourf(xs, ys, regions == 0, levels=[0.5, 1.5], colors=["#c6dbef"])
    ax.streamplot(xs, ys, velocity[..., 0], velocity[..., 1], color="#9aa5b1", density=1.2, linewidth=0.7)
    for demo in demos:
        ax.plot(demo.x[:, 0], demo.x[:, 1], color="black", lw=1.5)
        rollout = model.rollout(demo.start)
        ax.plot(rollout.positions[:, 0], rollout.positions[:, 1], color="#d62728", lw=1.2, ls="--")
    for start in grid[:: len(grid) // 7][1:]:
        rollout = model.rollout(start)
        ax.plot(rollout.positions[:, 0], rollout.positions[:, 1], color="#1f77b4", lw=0.9)
    ax.plot(*model.target, "k*", ms=12)
    ax.set_title(f"C-GMR, K = {report.n_components}: demonstrations (black), reproductions (red)")
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
