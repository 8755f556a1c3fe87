"""Equality with the Rust crates: model files made by the Rust command line ``cgmr``
load here and write back bit-identical, learning the same data with the same settings
gives the same file, and rollouts agree to the last bit."""

import numpy as np
import pytest

import cgmr
from conftest import curved_demos


@pytest.fixture(scope="module")
def rust_model(rust_cli, tmp_path_factory):
    folder = tmp_path_factory.mktemp("rust")
    demos = curved_demos(n_demos=4, n_samples=150)
    csv = folder / "demos.csv"
    cgmr.write_csv(demos, csv)
    path = folder / "model.cgmr"
    rust_cli("learn", str(csv), "-o", str(path), "--components", "1..5", "--seed", "3")
    return demos, path, folder


def test_a_rust_model_file_loads_and_saves_back_bit_identical(rust_model, tmp_path):
    _, path, _ = rust_model
    model = cgmr.load(path)
    assert model.to_bytes() == path.read_bytes()
    again = tmp_path / "again.cgmr"
    model.save(again)
    assert again.read_bytes() == path.read_bytes()


def test_learning_in_python_gives_the_rust_file(rust_model):
    demos, path, folder = rust_model
    # From the CSV the Rust side read, so both learn from the same numbers.
    read = cgmr.read_csv(folder / "demos.csv")
    assert read == demos
    model, _ = cgmr.learn(read, components=range(1, 6), seed=3)
    assert model.to_bytes() == path.read_bytes()


def test_a_python_model_file_works_in_rust(rust_cli, learned, tmp_path):
    model, _ = learned
    path = tmp_path / "python.cgmr"
    model.save(path)
    text = rust_cli("inspect", str(path), "--json")
    assert '"n_components"' in text or "components" in text
    rollout_csv = rust_cli("rollout", str(path), "--start", "10,5")
    compare_rollout(model.rollout([10.0, 5.0]), rollout_csv)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_rollouts_equal_the_rust_command_line(rust_cli, rust_model, integrator):
    _, path, _ = rust_model
    model = cgmr.load(path)
    for start in ["12,6", "-40,80"]:
        text = rust_cli(
            "rollout", str(path), "--start", start, "--dt", "0.005", "--integrator", integrator
        )
        python = model.rollout(
            np.array(start.split(","), dtype=float), 0.005, integrator=integrator
        )
        compare_rollout(python, text)


def compare_rollout(rollout, csv_text):
    lines = csv_text.strip().splitlines()
    header = lines[0].split(",")
    assert header[0] == "t" and header[-2:] == ["omega", "region"]
    rows = [line.split(",") for line in lines[1:]]
    numbers = np.array([[float(v) for v in row[:-1]] for row in rows])
    # The command line prints every number in its shortest exact form: equal to the bit.
    np.testing.assert_array_equal(rollout.times, numbers[:, 0])
    np.testing.assert_array_equal(rollout.positions, numbers[:, 1:-1])
    np.testing.assert_array_equal(rollout.omega, numbers[:, -1])
    assert [cgmr.REGIONS[r] for r in rollout.region] == [row[-1] for row in rows]
