"""bench/tune.py's protocol on small synthetic per-trial tables with known answers: the folds, the
choice of a grid point, cross-validation, the margin rule, nested CV, the family specs and the cache
key. No estimator runs."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))  # bench scripts import each other so

import tune  # noqa: E402
from sepahrs.runtime.params import Params  # noqa: E402


def table(*totals):
    """A (points, trials, 3) table from each point's per-trial totals; heading = total, inclination = total / 2."""
    totals = np.array(totals, dtype=float)
    return np.stack([totals, totals, totals / 2], axis=-1)


# A: 1 deg everywhere but 3 deg on trial 0; B: excellent on trial 0 only, 1.2 deg elsewhere.
# B is the in-sample best (mean 0.96 against 1.4), but only because of trial 0.
A = (3.0, 1.0, 1.0, 1.0, 1.0)
B = (0.0, 1.2, 1.2, 1.2, 1.2)
TRIALS = list(range(5))


def test_loto_folds_hold_each_trial_out_once():
    folds = tune.loto_folds([2, 5, 7])
    assert folds == [([5, 7], [2]), ([2, 7], [5]), ([2, 5], [7])]


def test_group_folds_partition_the_trials_by_label():
    folds = tune.group_folds(["rotation", "tapping", "rotation", "magnet"])
    assert folds == [([1, 3], [0, 2]), ([0, 2, 3], [1]), ([0, 1, 2], [3])]


def test_best_point_takes_the_lowest_mean_total_first_on_ties_and_skips_failed_runs():
    assert tune.best_point(table(A, B), TRIALS) == 1
    assert tune.best_point(table(A, B), [1, 2]) == 0
    assert tune.best_point(table((1.0, 2.0), (2.0, 1.0)), [0, 1]) == 0
    assert tune.best_point(table((math.nan, 0.0), (1.0, 1.0)), [0, 1]) == 1


def test_loto_sees_through_a_point_that_overfits_one_trial():
    held_out, choices = tune.cross_validated(table(A, B), tune.loto_folds(TRIALS))
    # Holding trial 0 out, A wins on the rest (1.0 < 1.2) and scores 3 there; otherwise B wins.
    assert choices == [0, 1, 1, 1, 1]
    np.testing.assert_allclose(held_out[:, 0], [3.0, 1.2, 1.2, 1.2, 1.2])
    np.testing.assert_allclose(held_out[:, 2], held_out[:, 0] / 2)  # every metric at the chosen point
    assert held_out[:, 0].mean() == pytest.approx(1.56)  # worse than the in-sample 0.96, and than A's 1.4


def test_logo_holds_a_whole_group_out_where_loto_keeps_a_sibling():
    # B is good on kind k only (trials 0, 1). LOTO keeps trial 1 in training when trial 0 is held out, so B
    # still wins there; LOGO holds the whole kind out, and A, better on kind m, is what it scores on kind k.
    figures, kinds = table((3.0, 3.0, 1.0, 1.0), (0.0, 0.0, 1.2, 1.2)), ["k", "k", "m", "m"]
    held_out, choices = tune.cross_validated(figures, tune.group_folds(kinds))
    assert choices == [0, 1]
    np.testing.assert_allclose(held_out[:, 0], [3.0, 3.0, 1.2, 1.2])
    loto, _ = tune.cross_validated(figures, tune.loto_folds(range(4)))
    np.testing.assert_allclose(loto[:, 0], [0.0, 0.0, 1.2, 1.2])


def test_standard_error():
    assert tune.standard_error([1.0, 2.0, 3.0]) == pytest.approx(1.0 / math.sqrt(3))
    np.testing.assert_allclose(tune.standard_error(table(A)[0]), [0.4, 0.4, 0.2])


def test_margin_rule_takes_the_simplest_family_within_the_margin_of_the_best():
    totals = [np.full(4, 1.0), np.full(4, 0.95), np.full(4, 0.90)]
    sizes = [0, 1, 2]
    assert tune.chosen_family(totals, sizes, margin=0.2) == 0
    assert tune.chosen_family(totals, sizes, margin=0.06) == 1
    assert tune.chosen_family(totals, sizes, margin=0.04) == 2
    assert tune.chosen_family(totals, [2, 1, 0], margin=0.06) == 2  # simplest by size, not by position
    assert tune.chosen_family(totals, [1, 1, 1], margin=0.06) == 1  # equal sizes: the first within the margin
    assert tune.chosen_family([np.ones(3), np.ones(3)], [1, 0], margin=0.0) == 1  # a tie goes to the simpler


def test_default_margin_is_the_paired_standard_error_of_the_difference():
    # Family 1 beats family 0 by 0.1 deg on average: on every trial alike, or by a scatter of gains and losses.
    simple = np.array([1.0, 2.0, 3.0, 4.0])
    consistent = simple - 0.1
    scattered = simple - np.array([0.5, -0.1, 0.0, 0.0])
    assert tune.chosen_family([simple, consistent], [0, 1]) == 1  # paired SE 0 < 0.1
    assert tune.standard_error(simple - scattered) == pytest.approx(0.135, abs=0.001)
    assert tune.chosen_family([simple, scattered], [0, 1]) == 0  # 0.1 < paired SE 0.135: not beaten by more
    assert tune.chosen_family([simple, scattered], [0, 1], margin=0.05) == 1


def test_nested_cv_runs_the_whole_protocol_inside_each_fold():
    # F0 = {A}; F1 = {A, B}. In every outer fold, inner LOTO shows that choosing within F1 does not pay
    # (B's advantage is one trial), so the protocol keeps F0 and A, and scores A on the held-out trial.
    tables, sizes = [table(A), table(A, B)], [0, 1]
    # (Chosen by in-sample figures instead, F1 would win every fold holding trial 0 in: 0.9 against 1.5.)
    held_out, choices = tune.nested_cross_validated(tables, sizes, tune.loto_folds(TRIALS), margin=0.1)
    assert choices == [(0, 0)] * 5
    np.testing.assert_allclose(held_out[:, 0], A)
    assert tune.protocol_choice(tables, sizes, TRIALS, margin=0.1) == (0, 0)  # on all trials: A, not B


def test_nested_cv_takes_a_bigger_family_that_is_better_everywhere():
    better = tuple(t - 0.5 for t in A)
    tables, sizes = [table(A), table(A, better)], [0, 1]
    held_out, choices = tune.nested_cross_validated(tables, sizes, tune.loto_folds(TRIALS))
    assert choices == [(1, 1)] * 5
    np.testing.assert_allclose(held_out[:, 0], better)


def test_nested_cv_can_be_worse_than_every_family_cv():
    # The family chosen changes with the fold: the procedure pays for the choice, which no family's CV shows.
    tables, sizes = [table((1.0, 1.0, 1.0, 1.0)), table((0.0, 2.0, 2.0, 2.0), (2.0, 0.8, 0.8, 0.8))], [0, 1]
    trials = list(range(4))
    family_cv = [tune.cross_validated(t, tune.loto_folds(trials))[0][:, 0].mean() for t in tables]
    held_out, _ = tune.nested_cross_validated(tables, sizes, tune.loto_folds(trials), margin=0.0)
    assert held_out[:, 0].mean() > max(family_cv)


def test_family_results_labels_in_sample_and_cv():
    r = tune.family_results(table(A, B), tune.loto_folds(TRIALS), tune.group_folds(["k"] * 2 + ["m"] * 3))
    assert r["in_sample"]["point"] == 1
    assert r["in_sample"]["mean"][0] == pytest.approx(0.96)
    assert r["loto"]["mean"][0] == pytest.approx(1.56)
    assert r["logo"]["choices"] == [0, 1]


def test_parsed_family_and_its_grid():
    family = tune.parsed_family("tau_acc=2,3 tau_mag=10,20,inf")
    assert family == {"tau_acc": (2.0, 3.0), "tau_mag": (10.0, 20.0, math.inf)}
    assert tune.free_size(family) == 2
    assert tune.free_size(tune.parsed_family("tau_acc=2 tau_mag=10,20")) == 1
    points = tune.grid_points(family)
    assert len(points) == 6 and points[1] == {"tau_acc": 2.0, "tau_mag": 20.0}
    assert tune.grid_points({}) == [{}]
    assert tune.point_label(points[2]) == "tau_acc=2 tau_mag=inf"
    assert tune.parsed_family("mag_rejection=true,false") == {"mag_rejection": (True, False)}


@pytest.mark.parametrize("spec, message", [
    ("tau_nonexistent=1,2", "unknown estimator parameter 'tau_nonexistent'"),
    ("tau_mag", "expected NAME=V,V"),
    ("tau_mag=1 tau_mag=2", "given twice"),
    ("tau_mag=1,,2", "tau_mag is a real number"),
    ("scheme=columns", "set by --scheme"),
])
def test_parsed_family_refuses_bad_specs(spec, message):
    with pytest.raises(ValueError, match=message):
        tune.parsed_family(spec)


def test_a_parameter_free_and_fixed_is_refused():
    with pytest.raises(ValueError, match="tau_mag"):
        tune.check_families([{}, {"tau_mag": (10.0, 20.0)}], {"tau_mag": 30.0})


def test_param_lines_paste_back():
    assert tune.param_lines({"tau_heading_bias": math.inf, "tau_mag": 20.0}) == ("--param tau_heading_bias=inf "
                                                                              "--param tau_mag=20")
    assert tune.param_lines({}) == "(the defaults)"


def test_trial_kind_is_the_one_motion_or_disturbance_group():
    categories = {"all_trials": "", "undisturbed": "", "rotation": "motion", "slow": "speed", "tapping": "disturbance"}
    assert tune.trial_kind(("all_trials", "undisturbed", "rotation", "slow"), categories) == "rotation"
    assert tune.trial_kind(("all_trials", "tapping"), categories) == "tapping"
    with pytest.raises(ValueError, match="exactly one"):
        tune.trial_kind(("all_trials", "slow"), categories)


def test_cache_key_covers_every_parameter_and_the_model():
    default_mag = Params().tau_mag
    key = tune.cache_key("orthogonal", "dcm", {"tau_mag": default_mag, "tau_acc": 2.0}, model_hash="aaaa")
    assert key == tune.cache_key("orthogonal", "dcm", {"tau_acc": 2.0}, model_hash="aaaa")  # a default given or not
    assert key == tune.cache_key("orthogonal", "dcm", {"tau_acc": 2.0, "tau_mag": default_mag}, model_hash="aaaa")
    assert key != tune.cache_key("orthogonal", "dcm", {"tau_acc": 2.0}, model_hash="bbbb")
    assert key != tune.cache_key("orthogonal", "dcm", {"tau_acc": 2.5}, model_hash="aaaa")
    assert key != tune.cache_key("unseparated", "dcm", {"tau_acc": 2.0}, model_hash="aaaa")
    assert key != tune.cache_key("orthogonal", "quaternion", {"tau_acc": 2.0}, model_hash="aaaa")
    assert tune.cache_key("orthogonal", "dcm", {}) != tune.cache_key("orthogonal", "dcm", {}, model_hash="other")


def test_cache_round_trip_and_missing_runs(tmp_path):
    path = tmp_path / "sub" / "tune.json"
    assert tune.load_cache(path) == {}
    cache = {"k1": {"01_a": {"total": 1.0, "heading": 0.9, "inclination": 0.4}}}
    tune.save_cache(path, cache)
    assert tune.load_cache(path) == cache
    assert not path.with_suffix(".partial").exists()
    assert tune.missing_runs(cache, ["k1", "k2"], ["/d/01_a.mat", "/d/02_b.mat"]) == [
        ("k1", "/d/02_b.mat"), ("k2", "/d/01_a.mat"), ("k2", "/d/02_b.mat")]
    np.testing.assert_allclose(tune.figure_table(cache, ["k1"], ["01_a"]), [[[1.0, 0.9, 0.4]]])


def test_default_cache_path_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert tune.default_cache_path() == tmp_path / "sepahrs" / "tune.json"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert tune.default_cache_path() == Path.home() / ".cache" / "sepahrs" / "tune.json"


def test_eta():
    assert tune.eta(0, 10, 0.0) == "ETA ?"
    assert tune.eta(5, 10, 65.0) == "ETA 1m05s"


def test_checked_family_refuses_a_name_the_model_lacks():
    with pytest.raises(ValueError, match=r"FAMILIES\[3\]: unknown estimator parameter 'tau_gone'; known: .*tau_mag"):
        tune.checked_family({"tau_gone": (1.0, 2.0)}, "FAMILIES[3]")
    assert tune.checked_family({"tau_mag": ("10", 20)}, "x") == {"tau_mag": (10.0, 20.0)}


def test_choice_counts_most_frequent_first():
    points = [{"tau_mag": 20.0}, {"tau_mag": 30.0}]
    assert tune.choice_counts([1, 0, 1, 1], points) == "tau_mag=30 ×3, tau_mag=20 ×1"


def test_the_channel_protocol_chooses_the_accelerometer_by_inclination_then_the_magnetometer_by_heading():
    """Accelerometer point 0 has the lower total, point 1 the lower inclination: the channel protocol takes 1;
    with it, magnetometer point 1 has the lower heading and is taken although point 0 has the lower total."""
    acc = np.stack([np.stack([np.full(5, 1.0), np.full(5, 1.0), np.full(5, 0.8)], axis=-1),
                    np.stack([np.full(5, 1.2), np.full(5, 1.2), np.full(5, 0.6)], axis=-1)])
    mag = np.stack([np.stack([np.full(5, 1.0), np.full(5, 0.9), np.full(5, 0.6)], axis=-1),
                    np.stack([np.full(5, 1.1), np.full(5, 0.8), np.full(5, 0.6)], axis=-1)])
    mag_tables = {(0, 0): [mag[::-1]], (0, 1): [mag]}
    assert tune.channel_choice([acc], [1], mag_tables, [1], TRIALS) == ((0, 1), (0, 1))
    assert tune.protocol_choice([acc], [1], TRIALS) == (0, 0)  # the one-stage protocol, by the total
    held_out, choices = tune.nested_channel_cross_validated([acc], [1], mag_tables, [1], tune.loto_folds(TRIALS))
    assert choices == [((0, 1), (0, 1))] * 5
    np.testing.assert_array_equal(held_out, mag[1])
