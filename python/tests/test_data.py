"""Demonstrations and CSV files."""

import numpy as np
import pytest

import cgmr


def test_velocities_default_to_forward_differences():
    demo = cgmr.Demonstration([0.0, 0.5, 1.0], [[2.0, 1.0], [1.0, 0.5], [0.0, 0.0]])
    np.testing.assert_array_equal(demo.v, [[-2.0, -1.0], [-2.0, -1.0], [0.0, 0.0]])
    assert len(demo) == 3 and demo.dim == 2 and demo.duration == 1.0
    np.testing.assert_array_equal(demo.start, [2.0, 1.0])
    np.testing.assert_array_equal(demo.end, [0.0, 0.0])


def test_given_velocities_are_kept_and_any_layout_or_dtype_is_accepted():
    x = np.asfortranarray(np.arange(8, dtype=np.int64).reshape(4, 2))
    v = np.ones((4, 2), dtype=np.float32)
    demo = cgmr.Demonstration(np.arange(4), x, v)
    np.testing.assert_array_equal(demo.x, x)
    np.testing.assert_array_equal(demo.v, v)


@pytest.mark.parametrize(
    "t, x, v, message",
    [
        ([0.0], [[1.0, 2.0]], None, "samples"),
        ([0.0, 1.0], [1.0, 2.0], None, "2-D"),
        ([0.0, 1.0, 2.0], [[1.0, 2.0], [3.0, 4.0]], None, "rows"),
        ([0.0, 0.0], [[1.0, 2.0], [3.0, 4.0]], None, "increasing"),
        ([0.0, 1.0], [[1.0, np.nan], [3.0, 4.0]], None, "finite"),
        ([0.0, 1.0], [[1.0, 2.0], [3.0, 4.0]], [[1.0, 2.0]], "shape"),
        ([0.0, 1.0], [["a", "b"], ["c", "d"]], None, "x"),
    ],
)
def test_bad_demonstrations_raise_input_errors(t, x, v, message):
    with pytest.raises(cgmr.InputError, match=message) as raised:
        cgmr.Demonstration(t, x, v)
    assert isinstance(raised.value, ValueError) and isinstance(raised.value, cgmr.Error)


def test_csv_round_trip_is_exact(tmp_path, demos):
    path = tmp_path / "demos.csv"
    cgmr.write_csv(demos, path)
    back = cgmr.read_csv(path)
    assert [d.id for d in back] == ["0", "1", "2"]
    for original, read in zip(demos, back):
        assert read == original


def test_csv_errors_name_the_line_and_missing_files_are_os_errors(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("demo,t,x1\n0,0,1\n0,zero,2\n")
    with pytest.raises(cgmr.InputError, match="line 3"):
        cgmr.read_csv(path)
    with pytest.raises(cgmr.FileError) as raised:
        cgmr.read_csv(tmp_path / "missing.csv")
    assert isinstance(raised.value, OSError)


def test_learn_rejects_what_is_not_a_demonstration(demos):
    with pytest.raises(cgmr.InputError, match=r"demos\[1\]"):
        cgmr.learn([demos[0], "not a demo"])
    with pytest.raises(cgmr.InputError, match="no demonstrations"):
        cgmr.learn([])
    with pytest.raises(cgmr.InputError, match="iterable"):
        cgmr.learn(3)


def test_the_stub_file_names_every_public_item():
    # The .pyi must not drift from the module: every public name of _cgmr is stubbed.
    import pathlib

    import cgmr._cgmr as native

    stub = (pathlib.Path(cgmr.__file__).parent / "_cgmr.pyi").read_text()
    for name in dir(native):
        if not name.startswith("__"):
            assert f"{name}" in stub, name
    assert (pathlib.Path(cgmr.__file__).parent / "py.typed").exists()


def test_synthetic_demonstrations_end_at_their_target():
    demos = cgmr.synthetic("spiral", dim=3, demos=4, samples=50, dt=0.02, target=[1.0, 2.0, 3.0])
    assert len(demos) == 4 and all(d.x.shape == (50, 3) for d in demos)
    for demo in demos:
        np.testing.assert_array_equal(demo.end, [1.0, 2.0, 3.0])
        assert demo.duration == pytest.approx(49 * 0.02, rel=1e-12)
    with pytest.raises(cgmr.InputError, match="shape"):
        cgmr.synthetic("circle")
    with pytest.raises(cgmr.InputError):
        cgmr.synthetic(dim=5)
