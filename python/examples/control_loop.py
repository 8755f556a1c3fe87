"""Run a learned model as an online controller: a simulated robot measures its position
with noise, the controller commands a velocity every 2 ms, and half-way the goal moves.

    python python/examples/control_loop.py [model.cgmr]

Without a model file, one is learned from made-up demonstrations first.
"""

import sys
import time

import numpy as np

import cgmr


def made_up_model() -> cgmr.Model:
    demos = cgmr.synthetic("s_curve", demos=3, samples=200, dt=0.01, scale=10.0)
    model, _ = cgmr.learn(demos, components=range(1, 8))
    return model


def main() -> None:
    model = cgmr.load(sys.argv[1]) if len(sys.argv) > 1 else made_up_model()
    rng = np.random.default_rng(0)
    dt = 0.002
    position = np.array([14.0, -3.0])  # not where any demonstration started
    controller = model.controller(position)
    velocity = np.empty(model.dim)
    moved_goal = model.target + np.array([2.0, 1.0])
    elapsed = 0.0
    for tick in range(6000):
        if tick == 3000:
            controller.set_target(moved_goal)
            print(f"t = {controller.time:.2f} s: goal moved to {moved_goal}")
        measured = position + rng.normal(scale=1e-3, size=model.dim)
        start = time.perf_counter()
        controller.step(measured, dt, out=velocity)
        elapsed += time.perf_counter() - start
        position = position + dt * velocity  # the robot follows the command
        if tick % 500 == 0:
            region = cgmr.REGIONS[controller.region]
            print(
                f"t = {controller.time:5.2f} s  x = {position.round(3)}  omega = {controller.omega:.2f}  "
                f"region {region}  distance to goal {np.linalg.norm(position - controller.target):.4f}"
            )
    print(f"final distance to the goal: {np.linalg.norm(position - controller.target):.2e}")
    print(f"mean time per step (Python call included): {elapsed / 6000 * 1e6:.2f} us")


if __name__ == "__main__":
    main()
