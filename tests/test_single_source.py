"""The model is the single source: a change in derive/ reaches every target by `sepahrs generate` alone.

In a temporary copy of the source tree, imported as the `sepahrs` package it is (the package map of
its pyproject.toml): change one expression of the model, regenerate, and the C backend (rebuilt
for the new model) and the Python backend agree again and differ from the unchanged model; a C
library built from other generated sources is rebuilt or refused with the command that fixes it,
never run; reordering a kernel's arguments or renaming a part of the state fails the C build.
Also: the estimator and the tools never import derive/, CasADi or SymPy, and run without them.
"""
import ast
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TREE_FOLDERS = ("derive", "generated", "runtime", "sepahrs", "tools", "docs")

# Runs Python with `sepahrs` imported from the tree named by SEPAHRS_TREE, mapped as pyproject.toml maps it.
BOOT = textwrap.dedent('''
    import importlib.abc, importlib.util, os, sys, tomllib
    from pathlib import Path
    TREE = Path(os.environ["SEPAHRS_TREE"])
    PACKAGES = tomllib.load(open(TREE / "pyproject.toml", "rb"))["tool"]["setuptools"]["package-dir"]

    class SourceTree(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name not in PACKAGES:
                return None
            folder = TREE / PACKAGES[name]
            return importlib.util.spec_from_file_location(name, folder / "__init__.py",
                                                          submodule_search_locations=[str(folder)])

    sys.meta_path.insert(0, SourceTree())
''')

# Prints the largest difference between the two backends' quaternions and the quaternion of the C backend
# at the end, on a simulated recording with a magnet.
COMPARE = textwrap.dedent('''
    import numpy as np
    from sepahrs import Estimator
    from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate
    sim = simulate(SimulationSettings(duration=30.0, seed=4, magnets=(MagnetPass(t_start=10.0, t_end=20.0),)))
    runs = {b: Estimator(attitude="dcm", backend=b).run(sim.gyr, sim.acc, sim.mag, dt=0.01) for b in ("c", "python")}
    print(float(np.max(np.abs(runs["c"].quaternion - runs["python"].quaternion))))
    print(" ".join(repr(float(x)) for x in runs["c"].quaternion[-1]))
''')


def copied_tree(destination):
    """The source tree's model, generated files, runtime, package face, tools and docs, without builds."""
    destination.mkdir()
    shutil.copy(ROOT / "pyproject.toml", destination)
    for folder in TREE_FOLDERS:
        shutil.copytree(ROOT / folder, destination / folder,
                        ignore=shutil.ignore_patterns("__pycache__", "*.so", "build"))
    return destination


def in_tree(tree, code, cache, env_overrides=None):
    """Runs `code` with sepahrs imported from `tree`; the C backend builds into `cache`."""
    env = dict(os.environ, SEPAHRS_TREE=str(tree), SEPAHRS_CACHE_DIR=str(cache), PYTHONDONTWRITEBYTECODE="1")
    env.update(env_overrides or {})
    return subprocess.run([sys.executable, "-c", BOOT + code], capture_output=True, text=True, env=env, cwd=tree)


def generate(tree, cache, *arguments):
    return in_tree(tree, f"from sepahrs.cli import main; main(['generate', *{list(arguments)!r}])", cache)


def edited(path, old, new):
    text = path.read_text()
    assert text.count(old) == 1, f"{path}: expected one {old!r}"
    path.write_text(text.replace(old, new))


def compare(tree, cache, **env):
    result = in_tree(tree, COMPARE, cache, env)
    assert result.returncode == 0, result.stderr
    difference, final = result.stdout.split("\n")[:2]
    return float(difference), [float(x) for x in final.split()], result.stderr


@pytest.fixture(scope="module")
def compiler():
    if not any(shutil.which(c) for c in (os.environ.get("CC") or "cc", "gcc", "clang")):
        pytest.skip("no C compiler: the C backend cannot be rebuilt")


def test_a_model_change_reaches_both_backends_by_generate_alone(tmp_path, compiler):
    """K_m -> 2 K_m in the orthogonal DCM scheme (derive/schemes.py): `generate --check` reports the stale files,
    `generate` writes them, and then the C backend runs the changed model (rebuilt into the cache for its hash)
    and agrees with the Python backend to 1e-12, both away from the unchanged model's result."""
    tree, cache = copied_tree(tmp_path / "tree"), tmp_path / "cache"
    before, before_final, _ = compare(tree, cache)
    assert before <= 1e-12
    edited(tree / "derive" / "schemes.py", "c2 = corrected(C_a[:, 1], K_m, correction_signal",
           "c2 = corrected(C_a[:, 1], 2 * K_m, correction_signal")
    stale = generate(tree, cache, "--check")
    assert stale.returncode == 1 and "sepahrs_filter_double.c" in stale.stdout, stale.stdout + stale.stderr
    assert generate(tree, cache).returncode == 0
    assert generate(tree, cache, "--check").returncode == 0
    after, after_final, log = compare(tree, cache)
    assert after <= 1e-12, f"the backends differ by {after} after the change"
    assert max(abs(a - b) for a, b in zip(after_final, before_final)) > 1e-6, "the change did not reach the C backend"
    assert "built the C backend" in log


def test_a_stale_compiled_library_is_rebuilt_or_refused_never_run(tmp_path, compiler):
    """The library `pip install` built from the unchanged model, installed beside a changed one: with a compiler
    it is replaced by a fresh build; without one the C backend refuses, naming the command that fixes it."""
    from sepahrs.runtime import c_backend

    tree, cache = copied_tree(tmp_path / "tree"), tmp_path / "cache"
    installed = c_backend.library_path()
    edited(tree / "derive" / "parameters.py", '_real("tau_mag", 20.0,', '_real("tau_mag", 10.0,')
    assert generate(tree, cache).returncode == 0
    shutil.copy(installed, tree / "runtime" / installed.name)  # an older build of the library
    refused = in_tree(tree, "from sepahrs import Estimator; Estimator(backend='c')", cache, {"PATH": "", "CC": ""})
    assert refused.returncode != 0
    message = refused.stderr.strip().splitlines()[-1]
    assert "StaleLibraryError" in message and "pip install -e ." in message and "does not match" in message, message
    difference, _, log = compare(tree, cache)
    assert difference <= 1e-12 and "built the C backend" in log


def compiled_runtime(tree):
    """The C runtime compiled against the tree's generated headers with warnings as errors."""
    cc = shutil.which(os.environ.get("CC") or "cc") or shutil.which("gcc")
    return subprocess.run([cc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-c",
                           f"-I{tree / 'generated' / 'c'}", f"-I{tree / 'runtime' / 'c'}",
                           str(tree / "runtime" / "c" / "sepahrs.c"), "-o", os.devnull], capture_output=True, text=True)


def renamed(path, old, new):
    """Every occurrence of old replaced (at least one)."""
    text = path.read_text()
    assert old in text, f"{path}: no {old!r}"
    path.write_text(text.replace(old, new))


REORDERED = ('(PARAMS, "sample_tuning", "sample") + state, ("motion_next", "outcome"),\n'
             '                   lambda p, t, s, m, r,',
             '(PARAMS, "sample", "sample_tuning") + state, ("motion_next", "outcome"),\n'
             '                   lambda p, s, t, m, r,')


@pytest.mark.parametrize("change,error", [
    (lambda derive: edited(derive / "kernels.py", *REORDERED), r"(incompatible )?pointer type( mismatch)?"),
    (lambda derive: renamed(derive / "estimator.py", '"bias"', '"gyr_bias"'), r"has no member named .bias."),
], ids=["the prediction's arguments reordered", "the memory's bias renamed"])
def test_a_changed_kernel_interface_fails_the_c_build(tmp_path, compiler, change, error):
    """The runtime passes each kernel argument by its type (a struct per layout) and reads the state by part name:
    a model change to either fails its build instead of passing the wrong data."""
    tree, cache = copied_tree(tmp_path / "tree"), tmp_path / "cache"
    assert compiled_runtime(tree).returncode == 0
    change(tree / "derive")
    assert generate(tree, cache).returncode == 0
    build = compiled_runtime(tree)
    assert build.returncode != 0 and re.search(error, build.stderr), build.stderr


def imported_modules(path):
    """Every module name a Python file imports (absolute, or relative resolved within sepahrs)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add(node.module or "")
    return names


@pytest.mark.parametrize("folder", ["runtime", "tools", "generated"])
def test_the_estimator_and_the_tools_never_import_the_model(folder):
    forbidden = re.compile(r"^(casadi|sympy|sepahrs\.derive)(\.|$)|^\.*derive(\.|$)")
    offending = {str(path.relative_to(ROOT)): sorted(n for n in imported_modules(path) if forbidden.match(n))
                 for path in (ROOT / folder).rglob("*.py")}
    assert not {p: n for p, n in offending.items() if n}, offending


NO_MODEL = "import sys; sys.modules['casadi'] = sys.modules['sympy'] = None\n"


def test_the_estimator_and_the_tools_run_without_casadi_and_sympy(tmp_path):
    """Both backends, `sepahrs evaluate`, `demo --no-plot`, `run` and `analyze` with CasADi and SymPy made
    unimportable; `sepahrs generate` then says which extra to install."""
    code = NO_MODEL + textwrap.dedent('''
        import numpy as np
        import sepahrs
        from sepahrs.tools.simulate import SimulationSettings, simulate
        sim = simulate(SimulationSettings(duration=5.0))
        q = [sepahrs.Estimator(backend=b).run(sim.gyr, sim.acc, sim.mag, dt=0.01).quaternion for b in ("c", "python")]
        assert np.max(np.abs(q[0] - q[1])) <= 1e-12
        print("estimator ok")
    ''')
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert result.returncode == 0 and "estimator ok" in result.stdout, result.stderr
    trial = tmp_path / "trial.csv"
    write = NO_MODEL + textwrap.dedent(f'''
        import numpy as np
        from sepahrs.tools.simulate import SimulationSettings, simulate
        sim = simulate(SimulationSettings(duration=5.0))
        t = np.arange(len(sim.gyr)) / sim.rate
        rows = np.column_stack([t, sim.gyr, sim.acc, sim.mag, sim.quaternion_true, np.ones(len(t))])
        header = "t,gx,gy,gz,ax,ay,az,mx,my,mz,ref_w,ref_x,ref_y,ref_z,movement"
        np.savetxt({str(trial)!r}, rows, delimiter=",", header=header, comments="")
    ''')
    assert subprocess.run([sys.executable, "-c", write], env=env).returncode == 0
    for arguments in (["evaluate", str(trial)], ["demo", "--no-plot", "--duration", "10", "--out", str(tmp_path)],
                      ["run", str(trial), "-o", str(tmp_path / "out.csv")], ["analyze"]):
        run = subprocess.run([sys.executable, "-c", NO_MODEL + f"from sepahrs.cli import main; main({arguments!r})"],
                             capture_output=True, text=True, env=env)
        assert run.returncode == 0, (arguments, run.stdout[-2000:], run.stderr[-2000:])
    refused = subprocess.run([sys.executable, "-c", NO_MODEL + "from sepahrs.cli import main; main(['generate'])"],
                             capture_output=True, text=True, env=env)
    assert refused.returncode != 0 and "pip install 'sepahrs[derive]'" in refused.stderr, refused.stderr


VARIANT = '''

def dcm_mag_stage_orthogonal_half(C_hat, C_a, mag, K_m, H, Z):
    """Method 2 at half the gain: a variant scheme added by tests/test_single_source.py."""
    return dcm_mag_stage_orthogonal(C_hat, C_a, mag, 0.5 * K_m, H, Z)
'''


def test_a_variant_scheme_added_in_derive_runs_in_both_backends(tmp_path, compiler):
    """docs/extending.md's walk-through: a scheme is a magnetometer stage in derive/schemes.py and a choice in
    derive/parameters.py; after `generate` the runtimes run it with no change of theirs, it agrees between the
    backends, and it is separated (its 9D tilt is the 6D run's, to the DCM form's rounding)."""
    tree, cache = copied_tree(tmp_path / "tree"), tmp_path / "cache"
    schemes = tree / "derive" / "schemes.py"
    edited(schemes, "\n\nDCM_MAG_STAGES = {", VARIANT + "\n\nDCM_MAG_STAGES = {")
    edited(schemes, '    "orthogonal": dcm_mag_stage_orthogonal,\n}',
           '    "orthogonal": dcm_mag_stage_orthogonal,\n    "orthogonal_half": dcm_mag_stage_orthogonal_half,\n}')
    edited(schemes, 'DCM_SCHEMES = ("unseparated", "columns", "orthogonal")',
           'DCM_SCHEMES = ("unseparated", "columns", "orthogonal", "orthogonal_half")')
    edited(tree / "derive" / "parameters.py", '"method 2: the horizontal field corrects the heading only"))',
           '"method 2: the horizontal field corrects the heading only", "method 2 at half the gain"))')
    edited(tree / "derive" / "parameters.py", 'SCHEME = Choice("scheme", ("unseparated", "columns", "orthogonal"), (',
           'SCHEME = Choice("scheme", ("unseparated", "columns", "orthogonal", "orthogonal_half"), (')
    assert generate(tree, cache).returncode == 0
    run = in_tree(tree, textwrap.dedent('''
        import numpy as np
        from sepahrs import Estimator
        from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate
        sim = simulate(SimulationSettings(duration=20.0, seed=5, magnets=(MagnetPass(t_start=5.0, t_end=15.0),)))
        c, py = (Estimator(scheme="orthogonal_half", attitude="dcm", backend=b).run(sim.gyr, sim.acc, sim.mag, dt=0.01)
                 for b in ("c", "python"))
        assert np.max(np.abs(c.quaternion - py.quaternion)) <= 1e-12


        def ups(mags):
            est, out = Estimator(scheme="orthogonal_half", attitude="dcm"), []
            for gyr, acc, mag in zip(sim.gyr, sim.acc, mags):
                est.update(gyr, acc, mag, dt=0.01)
                out.append(est.dcm[:, 2])
            return np.array(out)

        assert np.max(np.abs(ups(sim.mag) - ups([None] * len(sim.gyr)))) <= 1e-11  # the DCM form's rounding
        print("variant ok")
    '''), cache)
    assert run.returncode == 0 and "variant ok" in run.stdout, run.stderr
