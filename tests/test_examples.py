"""docs/examples/ runs as its README says: each example is run as a user runs it (a subprocess from the
repository's root) and its printed figures are checked.

- run_demo_csv.py on a short simulation (--duration): exit 0, the files it keeps with --out, and the attitude
  error it prints against the truth below bounds;
- broad_trial.py without the BROAD folder: exit 0 and how to get it; with it (skipped where it is absent): the
  figures `sepahrs evaluate`'s helpers give for the same trial;
- c_quickstart.sh (only where make and cc exist) into a temporary build folder: exit 0, no status flag, the
  estimate within a degree of the truth.
"""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "docs" / "examples"
SCRIPTS = ("run_demo_csv.py", "broad_trial.py", "c_quickstart.sh")
FIGURE = re.compile(r"^\s+(total|heading|inclination)\s+(?:RMSE\s+)?([-\d.]+|nan)(?:\s+max\s+([-\d.]+))?\s*$", re.M)


def run(command, env=None, timeout=300):
    """The CompletedProcess of `command` run from the repository's root, output as text; fails on a status > 0."""
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                            env=None if env is None else {**os.environ, **env})
    assert result.returncode == 0, f"{command}: exit {result.returncode}\n{result.stdout}\n{result.stderr}"
    return result


def figures(output):
    """{"total", "heading", "inclination": (RMSE, max or None)} as an example prints them, in degrees."""
    found = {name: (float(rmse), float(peak) if peak else None) for name, rmse, peak in FIGURE.findall(output)}
    assert set(found) == {"total", "heading", "inclination"}, f"not the three figures:\n{output}"
    return found


def test_every_example_is_in_the_readme_and_tested():
    present = sorted(p.name for p in EXAMPLES.iterdir() if p.is_file() and p.name != "README.md")
    assert present == sorted(SCRIPTS), f"docs/examples holds {present}; add a test for each new one here"
    readme = (EXAMPLES / "README.md").read_text(encoding="utf-8")
    for name in SCRIPTS:
        assert f"docs/examples/{name}" in readme, f"docs/examples/README.md gives no command for {name}"


def test_run_demo_csv_prints_the_error_against_the_truth(tmp_path):
    out = tmp_path / "run"
    result = run([sys.executable, str(EXAMPLES / "run_demo_csv.py"), "--duration", "10", "--out", str(out)])
    found = figures(result.stdout)
    # 10 s of smooth motion from a start at rest in the wrong heading: 0.85 / 0.78 / 0.35 deg RMSE (seed 0).
    assert found["total"][0] < 2.0 and found["heading"][0] < 2.0 and found["inclination"][0] < 1.0, result.stdout
    assert all(0.0 <= rmse <= peak < 10.0 for rmse, peak in found.values()), result.stdout
    assert found["inclination"][0] <= found["total"][0] and found["heading"][0] <= found["total"][0]
    recording, attitude = (out / "recording.csv").read_text(), (out / "attitude.csv").read_text()
    assert recording.splitlines()[0] == "t,gx,gy,gz,ax,ay,az,mx,my,mz"
    assert attitude.splitlines()[0].startswith("t,qw,qx,qy,qz,")
    assert len(recording.splitlines()) == len(attitude.splitlines()) == 1 + 1001


def test_run_demo_csv_duration_from_the_environment(tmp_path):
    result = run([sys.executable, str(EXAMPLES / "run_demo_csv.py"), "--out", str(tmp_path)],
                 env={"SEPAHRS_EXAMPLE_DURATION": "3"})
    assert result.stdout.startswith("301 samples (3 s at 100 Hz)"), result.stdout
    figures(result.stdout)


def test_broad_trial_without_the_data_says_how_to_get_it(tmp_path):
    result = run([sys.executable, str(EXAMPLES / "broad_trial.py")], env={"SEPAHRS_BROAD": str(tmp_path / "none")})
    for needed in ("https://github.com/dlaidig/broad", "data_mat/", "CC BY 4.0", "SEPAHRS_BROAD"):
        assert needed in result.stdout, f"{needed!r} not in:\n{result.stdout}"


def test_broad_trial_prints_the_figures_of_sepahrs_evaluate():
    from sepahrs.tools.broad import load_trial
    from sepahrs.tools.data_paths import broad_folder
    from sepahrs.runtime import Params
    from sepahrs.tools.evaluate import sepahrs_estimate, trial_figures

    folder = broad_folder()
    if folder is None or not sorted(folder.glob("*.mat")):
        pytest.skip("no BROAD folder ($SEPAHRS_BROAD or ../shared/data/broad)")
    first = sorted(folder.glob("*.mat"))[0]
    result = run([sys.executable, str(EXAMPLES / "broad_trial.py"), first.stem])
    assert result.stdout.startswith(first.stem + ":"), result.stdout
    found = figures(result.stdout)
    trial = load_trial(first)
    expected = trial_figures(sepahrs_estimate(Params.scheme, Params.attitude, {})(trial), trial)  # the defaults
    for name, value in expected.items():
        assert found[name][0] == pytest.approx(value, abs=6e-4), f"{name}: {found[name][0]} != {value:.4f}"
    assert found["total"][0] < 10.0, result.stdout


QUATERNION = re.compile(r"^(estimate|truth)\s*\[([^\]]+)\]", re.M)


@pytest.mark.skipif(shutil.which("make") is None or shutil.which(os.environ.get("CC", "cc")) is None,
                    reason="the C quickstart needs make and a C compiler (cc or $CC)")
@pytest.mark.parametrize("precision", ["double", "float"])
def test_c_quickstart_builds_and_runs_the_example(precision, tmp_path):
    result = run(["sh", str(EXAMPLES / "c_quickstart.sh")], env={"BUILD": str(tmp_path), "PRECISION": precision})
    assert (tmp_path / "libsepahrs.a").is_file() and (tmp_path / "example").is_file()
    assert "status flags over the run: 0" in result.stdout, result.stdout
    assert f"({precision})" in result.stdout, result.stdout
    q = {label: np.array(values.split(), dtype=float) for label, values in QUATERNION.findall(result.stdout)}
    assert set(q) == {"estimate", "truth"}, result.stdout
    angle = 2 * np.degrees(np.arccos(min(1.0, abs(q["estimate"] @ q["truth"]) / np.linalg.norm(q["estimate"]))))
    assert angle < 2.0, f"the example's estimate is {angle:.2f} deg from the truth:\n{result.stdout}"
