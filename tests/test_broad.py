"""BROAD loaders, the dataset's error metric, and `sepahrs evaluate`.

Loader and metric tests use small synthetic files written to a temporary folder. The
real-data test evaluates one BROAD trial from the BROAD folder ($SEPAHRS_BROAD, else
../shared/data/broad beside the repo where present) and compares with the figures recorded
in docs/results.md; it is skipped, saying so, when the data is absent.
"""
import json
import re
from pathlib import Path

import h5py
import numpy as np
import pytest
from scipy.io import loadmat, savemat
from scipy.spatial.transform import Rotation

from sepahrs.tools import broad, evaluate, metrics
from sepahrs.tools.data_paths import WHERE, broad_folder

REPO = Path(__file__).resolve().parents[1]
BROAD_DATA = broad_folder()
RESULTS = REPO / "docs" / "results.md"
RATE = 100.0  # Hz, synthetic trials
G, H, Z = 9.81, 18.9, -46.9  # m/s^2, uT: synthetic Earth at rest


# ---------------------------------------------------------------- synthetic data

def axis_angle_quaternion(axis, degrees):
    """[w x y z] of a rotation by `degrees` about unit `axis`."""
    half = np.radians(degrees) / 2.0
    return np.concatenate([[np.cos(half)], np.sin(half) * np.asarray(axis, dtype=float)])


def stationary_fields(q_true, n=400):
    """BROAD fields of a sensor at rest in attitude q_true (body -> ENU): exact acc and mag, zero gyro."""
    w, x, y, z = q_true
    C = Rotation.from_quat([x, y, z, w]).as_matrix().T  # C_{n->b} = R(q)^T
    movement = np.zeros((n, 1), dtype=np.uint8)
    movement[n // 4:] = 1
    return {"imu_gyr": np.zeros((n, 3)), "imu_acc": np.tile(G * C[:, 2], (n, 1)),
            "imu_mag": np.tile(C @ [0.0, H, Z], (n, 1)), "opt_quat": np.tile(q_true, (n, 1)),
            "opt_pos": np.zeros((n, 3)), "movement": movement, "sampling_rate": np.array([[RATE]])}


def random_fields(rng, n=50):
    """BROAD fields of random content and the right shapes (a NaN reference row included)."""
    quat = rng.normal(size=(n, 4))
    quat[3] = np.nan
    return {"imu_gyr": rng.normal(size=(n, 3)), "imu_acc": rng.normal(size=(n, 3)),
            "imu_mag": rng.normal(size=(n, 3)), "opt_quat": quat / np.linalg.norm(quat, axis=1, keepdims=True),
            "opt_pos": rng.normal(size=(n, 3)), "movement": (rng.random((n, 1)) > 0.3).astype(np.uint8),
            "sampling_rate": np.array([[RATE]])}


def write_trials_json(folder, groups_by_trial):
    """A BROAD-style trials.json in `folder` giving each trial its groups."""
    trials = {name: {"description": "", "groups": list(groups)} for name, groups in groups_by_trial.items()}
    (folder / "trials.json").write_text(json.dumps({"groups": [], "trials": trials}))


def write_hdf5(path, fields):
    """BROAD's hdf5 layout: every field a dataset in the root."""
    with h5py.File(path, "w") as f:
        for name, value in fields.items():
            f.create_dataset(name, data=value)


def write_csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(row) for row in rows) + "\n")


# ---------------------------------------------------------------- loaders

def test_mat_trial_keeps_values_shapes_and_groups(tmp_path, rng):
    fields = random_fields(rng)
    savemat(tmp_path / "07_fast.mat", fields)
    write_trials_json(tmp_path, {"07_fast": ["all_trials", "fast"]})
    trial = broad.load_trial(tmp_path / "07_fast.mat")
    assert trial.name == "07_fast" and trial.groups == ("all_trials", "fast")
    np.testing.assert_array_equal(trial.gyr, fields["imu_gyr"])
    np.testing.assert_array_equal(trial.mag, fields["imu_mag"])
    np.testing.assert_array_equal(trial.quat_ref, fields["opt_quat"])
    assert trial.movement.dtype == bool and trial.movement.shape == (50,)
    np.testing.assert_array_equal(trial.movement, fields["movement"].ravel() == 1)
    assert trial.rate == RATE and trial.dt == pytest.approx(1.0 / RATE)


def test_hdf5_written_from_a_mat_trial_loads_identically(tmp_path, rng):
    savemat(tmp_path / "a.mat", random_fields(rng))
    mat = {k: v for k, v in loadmat(tmp_path / "a.mat").items() if not k.startswith("__")}
    (tmp_path / "h5").mkdir()
    write_hdf5(tmp_path / "h5" / "a.hdf5", mat)
    from_mat, from_hdf5 = broad.load_trial(tmp_path / "a.mat"), broad.load_trial(tmp_path / "h5" / "a.hdf5")
    for field in ("gyr", "acc", "mag", "quat_ref", "movement"):
        np.testing.assert_array_equal(getattr(from_hdf5, field), getattr(from_mat, field), err_msg=field)
    assert from_hdf5.rate == from_mat.rate


def test_trial_without_trials_json_has_no_groups(tmp_path, rng):
    savemat(tmp_path / "x.mat", random_fields(rng))
    assert broad.load_trial(tmp_path / "x.mat").groups == ()


def test_load_trials_reads_a_folder_sorted_and_single_files(tmp_path, rng):
    for name in ("b", "a"):
        savemat(tmp_path / f"{name}.mat", random_fields(rng))
    (tmp_path / "notes.txt").write_text("not a recording")
    assert [t.name for t in broad.load_trials([tmp_path])] == ["a", "b"]
    assert [t.name for t in broad.load_trials([tmp_path / "b.mat", tmp_path / "a.mat"])] == ["b", "a"]


def test_csv_without_mag_or_reference(tmp_path):
    rows = [[f"{0.01 * k:.2f}", "0.1", "0", "0", "0", "0", "9.81"] for k in range(5)]
    write_csv(tmp_path / "r.csv", ["t", "gx", "gy", "gz", "ax", "ay", "az"], rows)
    trial = broad.load_trial(tmp_path / "r.csv")
    assert trial.mag is None and trial.quat_ref is None
    assert trial.gyr.shape == (5, 3) and trial.movement.all() and trial.rate == pytest.approx(100.0)


def test_csv_with_reference_movement_and_a_missing_mag_sample(tmp_path):
    header = ["t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz", "ref_w", "ref_x", "ref_y", "ref_z",
              "movement"]
    rows = [["0.0", "0", "0", "0", "0", "0", "9.81", "0", "18", "-40", "1", "0", "0", "0", "0"],
            ["0.5", "0", "0", "0", "0", "0", "9.81", "", "", "", "1", "0", "0", "0", "1"],
            ["1.0", "0", "0", "0", "0", "0", "9.81", "0", "18", "-40", "", "", "", "", "1"]]
    write_csv(tmp_path / "r.csv", header, rows)
    trial = broad.load_trial(tmp_path / "r.csv")
    assert np.isnan(trial.mag[1]).all() and not np.isnan(trial.mag[[0, 2]]).any()
    np.testing.assert_array_equal(trial.quat_ref[0], [1, 0, 0, 0])
    assert np.isnan(trial.quat_ref[2]).all()
    np.testing.assert_array_equal(trial.movement, [False, True, True])
    assert trial.rate == pytest.approx(2.0)


@pytest.mark.parametrize("field", broad.BROAD_FIELDS)
def test_missing_field_is_named(tmp_path, rng, field):
    fields = random_fields(rng)
    del fields[field]
    savemat(tmp_path / "t.mat", fields)
    with pytest.raises(ValueError, match=rf"t\.mat: missing field\(s\) {field}"):
        broad.load_trial(tmp_path / "t.mat")


@pytest.mark.parametrize("field, value, message", [
    ("imu_acc", np.zeros((50, 2)), r"imu_acc has shape \(50, 2\), expected \(50, 3\)"),
    ("imu_gyr", np.zeros((3, 50)), r"imu_gyr has shape \(3, 50\), expected \(50, 3\)"),
    ("opt_quat", np.zeros((49, 4)), r"opt_quat has shape \(49, 4\), expected \(50, 4\)"),
    ("movement", np.zeros((50, 2)), r"movement has shape \(50, 2\)"),
    ("movement", np.full((50, 1), 2), r"movement must hold only 0/1"),
    ("sampling_rate", np.array([[-1.0]]), r"sampling_rate must be one positive number"),
    ("sampling_rate", np.array([[100.0, 200.0]]), r"sampling_rate must be one positive number"),
])
def test_wrong_shape_or_value_is_named(tmp_path, rng, field, value, message):
    fields = random_fields(rng)
    fields[field] = value
    savemat(tmp_path / "t.mat", fields)
    with pytest.raises(ValueError, match=r"t\.mat: field " + message):
        broad.load_trial(tmp_path / "t.mat")


def test_hdf5_missing_field_is_named(tmp_path, rng):
    fields = random_fields(rng)
    del fields["imu_mag"]
    write_hdf5(tmp_path / "t.hdf5", fields)
    with pytest.raises(ValueError, match=r"t\.hdf5: missing field\(s\) imu_mag"):
        broad.load_trial(tmp_path / "t.hdf5")


def test_unreadable_and_unknown_files_are_refused(tmp_path):
    (tmp_path / "bad.mat").write_text("not matlab")
    (tmp_path / "bad.hdf5").write_text("not hdf5")
    (tmp_path / "x.txt").write_text("")
    for name, message in (("bad.mat", "cannot read as a MATLAB file"), ("bad.hdf5", "cannot read as HDF5"),
                          ("x.txt", "unknown recording format")):
        with pytest.raises(ValueError, match=message):
            broad.load_trial(tmp_path / name)


def test_csv_with_part_of_the_reference_is_refused(tmp_path):
    write_csv(tmp_path / "r.csv", ["t", "gx", "gy", "gz", "ax", "ay", "az", "ref_w", "ref_x"],
              [["0", "0", "0", "0", "0", "0", "9.8", "1", "0"], ["1", "0", "0", "0", "0", "0", "9.8", "1", "0"]])
    with pytest.raises(ValueError, match=r"r\.csv: columns ref_w,ref_x,ref_y,ref_z come all four"):
        broad.load_trial(tmp_path / "r.csv")


def test_paths_that_give_no_or_duplicate_trials_are_refused(tmp_path, rng):
    with pytest.raises(ValueError, match="no such file or folder"):
        broad.load_trials([tmp_path / "absent.mat"])
    with pytest.raises(ValueError, match="no .* recordings in this folder"):
        broad.load_trials([tmp_path])
    savemat(tmp_path / "a.mat", random_fields(rng))
    write_hdf5(tmp_path / "a.hdf5", random_fields(rng))
    with pytest.raises(ValueError, match="trial 'a' loaded twice"):
        broad.load_trials([tmp_path])


# ---------------------------------------------------------------- metric

UP, EAST = [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]


def random_reference(rng, n=20):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


# The authors' inclination 2·acos(sqrt(w² + z²)) resolves ~1e-8 rad near zero (acos at 1).
ACOS_RESOLUTION_DEG = 1e-5


def test_pure_heading_error(rng):
    q_ref = random_reference(rng)
    q_est = metrics.quaternion_product(axis_angle_quaternion(UP, 10.0), q_ref)  # turned about ENU up
    angles = {k: np.degrees(v) for k, v in metrics.error_angles(q_est, q_ref).items()}
    np.testing.assert_allclose(angles["heading"], 10.0, atol=1e-9)
    np.testing.assert_allclose(angles["inclination"], 0.0, atol=ACOS_RESOLUTION_DEG)
    np.testing.assert_allclose(angles["total"], 10.0, atol=1e-9)


def test_pure_inclination_error(rng):
    q_ref = random_reference(rng)
    q_est = metrics.quaternion_product(axis_angle_quaternion(EAST, 10.0), q_ref)  # tilted about ENU east
    angles = {k: np.degrees(v) for k, v in metrics.error_angles(q_est, q_ref).items()}
    np.testing.assert_allclose(angles["heading"], 0.0, atol=1e-9)
    np.testing.assert_allclose(angles["inclination"], 10.0, atol=1e-9)
    np.testing.assert_allclose(angles["total"], 10.0, atol=1e-9)


def test_tilt_after_heading_splits_exactly(rng):
    """q_err = tilt(a about a horizontal axis) ⊗ heading(b about up): heading b, inclination a."""
    a, b = 20.0, 30.0
    q_ref = random_reference(rng)
    horizontal = np.array([np.cos(0.7), np.sin(0.7), 0.0])
    q_err = metrics.quaternion_product(axis_angle_quaternion(horizontal, a), axis_angle_quaternion(UP, b))
    angles = {k: np.degrees(v) for k, v in metrics.error_angles(metrics.quaternion_product(q_err, q_ref),
                                                                 q_ref).items()}
    np.testing.assert_allclose(angles["heading"], b, atol=1e-9)
    np.testing.assert_allclose(angles["inclination"], a, atol=1e-9)
    expected_total = np.degrees(2 * np.arccos(np.cos(np.radians(a) / 2) * np.cos(np.radians(b) / 2)))
    np.testing.assert_allclose(angles["total"], expected_total, atol=1e-9)


def test_total_error_is_the_rotation_angle_and_ignores_sign_and_scale(rng):
    q_ref, q_est = random_reference(rng), random_reference(rng)
    expected = (Rotation.from_quat(q_est[:, [1, 2, 3, 0]]) * Rotation.from_quat(q_ref[:, [1, 2, 3, 0]]).inv())
    total = metrics.error_angles(-3.0 * q_est, q_ref)["total"]
    np.testing.assert_allclose(total, expected.magnitude(), atol=1e-9)


def test_missing_reference_gives_nan_errors_that_rmse_ignores():
    q_ref = np.array([[1.0, 0, 0, 0], [np.nan] * 4, [0.0, 0, 0, 0], [1.0, 0, 0, 0]])
    q_est = np.stack([axis_angle_quaternion(UP, d) for d in (3.0, 50.0, 50.0, 4.0)])
    heading = metrics.error_angles(q_est, q_ref)["heading"]
    assert np.isnan(heading[1]) and np.isnan(heading[2])
    assert np.degrees(metrics.rmse(heading)) == pytest.approx(np.sqrt((9 + 16) / 2))
    assert np.degrees(metrics.rmse(heading, [False, True, True, True])) == pytest.approx(4.0)
    assert np.isnan(metrics.rmse(heading, [False, True, True, False]))


def test_rmse_degrees_uses_only_the_mask():
    q_ref = np.tile([1.0, 0, 0, 0], (3, 1))
    q_est = np.stack([axis_angle_quaternion(EAST, d) for d in (90.0, 3.0, 4.0)])
    figures = metrics.rmse_degrees(q_est, q_ref, [False, True, True])
    assert figures["inclination"] == pytest.approx(np.sqrt(12.5))
    assert figures["heading"] == pytest.approx(0.0, abs=1e-9)


# ---------------------------------------------------------------- evaluate: parameters and summary

def test_parsed_params_converts_each_value_to_its_parameters_type():
    params = evaluate.parsed_params(["tau_acc=3", "estimate_field=false", "field_horizontal=18.9",
                                     " field_up = -46.9 ", "mag_rejection=on", "tau_mag=inf", "scheme=columns"])
    assert params == {"tau_acc": 3.0, "estimate_field": False, "field_horizontal": 18.9, "field_up": -46.9,
                      "mag_rejection": True, "tau_mag": float("inf"), "scheme": "columns"}
    assert [type(value) for value in params.values()] == [float, bool, float, float, bool, float, str]


@pytest.mark.parametrize("pair, message", [
    ("tau_acc", "expected K=V"),
    ("=3", "expected K=V"),
    ("field=[18.9, -46.9]", "unknown estimator parameter 'field'"),
    ("g=9.8", "unknown estimator parameter 'g'"),
    ("estimate_field=maybe", "estimate_field is a boolean"),
    ("mag_rejection=2", "mag_rejection is a boolean"),
    ("tau_acc=3s", "tau_acc is a real number"),
    ("gravity=", "gravity is a real number"),
    ("scheme=diagonal", "scheme must be one of"),
])
def test_parsed_params_refuses_a_bad_pair_naming_it_and_the_parameter(pair, message):
    with pytest.raises(ValueError, match=re.escape(f"--param {pair!r}: {message}")):
        evaluate.parsed_params([pair])


def fake_trial(name, groups):
    return broad.Trial(name=name, path=Path(name), gyr=None, acc=None, mag=None, quat_ref=None,
                       movement=None, rate=RATE, groups=tuple(groups))


def test_summary_groups_are_means_over_the_trials_present():
    trials = [fake_trial("a", ["all", "slow"]), fake_trial("b", ["all"]), fake_trial("c", ["all", "slow"])]
    figures = {n: {"total": t, "heading": t / 2, "inclination": t / 4} for n, t in zip("abc", (1.0, 2.0, 6.0))}
    result = evaluate.summary(figures, trials)
    assert result["trials"] == figures
    assert result["groups"]["slow"] == {"total": 3.5, "heading": 1.75, "inclination": 0.875}
    assert result["groups"]["all"]["total"] == pytest.approx(3.0) and result["mean"]["total"] == pytest.approx(3.0)


# ---------------------------------------------------------------- evaluate: end to end

def run_cli(argv, capsys):
    """`sepahrs ARGV...` -> (exit code, stdout, stderr)."""
    from sepahrs.cli import main
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


@pytest.mark.parametrize("extra", [[], ["--no-mag"], ["--attitude", "quaternion", "--scheme", "unseparated"],
                                   ["--param", "estimate_field=false", "--param", f"field_horizontal={H}",
                                    "--param", f"field_up={Z}", "--param", f"gravity={G}"]])
def test_evaluate_json_on_a_stationary_trial_is_exact(tmp_path, capsys, extra):
    """At rest with exact sensors the initial alignment is the truth: all errors ~0, in the exact JSON shape.

    This also proves the estimator's output frame is BROAD's (body -> ENU, scalar first).
    Heading is not checked with --no-mag (6D has no heading reference)."""
    q_true = metrics.quaternion_product(axis_angle_quaternion(UP, -35.0), axis_angle_quaternion(EAST, 20.0))
    savemat(tmp_path / "rest.mat", stationary_fields(q_true))
    write_trials_json(tmp_path, {"rest": ["all_trials", "stationary"]})
    code, out, err = run_cli(["evaluate", str(tmp_path), "--json"] + extra, capsys)
    assert code == 0, err
    result = json.loads(out)
    assert set(result) == {"trials", "groups", "mean"}
    assert set(result["trials"]) == {"rest"} and set(result["groups"]) == {"all_trials", "stationary"}
    for figures in [result["mean"], *result["trials"].values(), *result["groups"].values()]:
        assert set(figures) == set(evaluate.METRICS)
        checked = ("inclination",) if "--no-mag" in extra else evaluate.METRICS
        assert all(figures[m] < 1e-4 for m in checked), figures
    assert "1/1" in err  # the progress bar


def test_evaluate_refuses_bad_parameters_and_paths(tmp_path, capsys):
    code, _, err = run_cli(["evaluate", str(tmp_path / "absent"), "--json"], capsys)
    assert code == 2 and "no such file or folder" in err
    savemat(tmp_path / "rest.mat", stationary_fields(np.array([1.0, 0, 0, 0])))
    for pair, named in (("no_such_parameter=1", "no_such_parameter"), ("estimate_field=maybe", "estimate_field"),
                        ("tau_mag=soon", "tau_mag"), ("tau_mag=-1", "tau_mag"),
                        ("estimate_field=false", "field_horizontal")):  # without the field it replaces
        code, _, err = run_cli(["evaluate", str(tmp_path), "--param", pair], capsys)
        assert code == 2 and named in err and "Traceback" not in err, pair


def test_evaluate_plot_writes_pngs(tmp_path, capsys):
    savemat(tmp_path / "rest.mat", stationary_fields(np.array([1.0, 0, 0, 0])))
    write_trials_json(tmp_path, {"rest": ["all_trials"]})
    code, out, err = run_cli(["evaluate", str(tmp_path / "rest.mat"), "--plot", str(tmp_path / "img")], capsys)
    assert code == 0, err
    assert re.search(r"^\| rest +\|", out, flags=re.M) and re.search(r"^\| all_trials +\|", out, flags=re.M)
    for name in ("rest.png", "groups.png"):
        assert (tmp_path / "img" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------- real data

def recorded_regression():
    """The fenced ```json block of docs/results.md that holds the key "regression"."""
    for block in re.findall(r"```json\n(.*?)\n```", RESULTS.read_text(), flags=re.S):
        data = json.loads(block)
        if "regression" in data:
            return data["regression"]
    raise AssertionError(f'{RESULTS}: no ```json block with a "regression" key')


def test_one_broad_trial_matches_docs_results(capsys, tmp_path):
    """The recorded trial, from its .mat and from an .hdf5 copy written here, gives the figures of docs/results.md."""
    recorded = recorded_regression()
    path = BROAD_DATA / f"{recorded['trial']}.mat" if BROAD_DATA else None
    if path is None or not path.is_file():
        pytest.skip(f"BROAD trial {recorded['trial']}.mat not found in the BROAD folder ({BROAD_DATA or 'none'}): "
                    f"{WHERE}")
    write_hdf5(tmp_path / f"{recorded['trial']}.hdf5",
               {k: v for k, v in loadmat(path).items() if not k.startswith("__") and k != "info"})
    options = ["--json", "--scheme", recorded["scheme"], "--attitude", recorded["attitude"]]
    for source in (path, tmp_path / f"{recorded['trial']}.hdf5"):
        code, out, err = run_cli(["evaluate", str(source)] + options, capsys)
        assert code == 0, err
        figures = json.loads(out)["trials"][recorded["trial"]]
        for metric in evaluate.METRICS:
            assert figures[metric] == pytest.approx(recorded["figures"][metric], abs=0.01), (source, metric)
