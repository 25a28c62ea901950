"""The ``noise_dominated`` soft flag (estimators.noise): set where the fit's standard error exceeds
1/9 of the estimate, never on exact fields, the number kept, and on noisy exact fields the ``ok``
estimates stay within 50 % of the exact value. Measured numbers: benchmarks/measure_noise_dominated.py
and the module docstring."""

import numpy as np
import pytest

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.analysis.tables import summary_table
from mpsshear.datamodel import FLUID, case_of
from mpsshear.estimators import METHODS, noise
from mpsshear.estimators import status as st


def with_noise(ds, fraction, seed):
    """``ds`` with Gaussian noise of ``fraction`` of the largest fluid speed component on every fluid
    velocity component (as benchmarks/measure_noise_dominated.py)."""
    ds = ds.copy(deep=True)
    v = ds["velocity"].values
    fluid = ds["kind"].values == FLUID
    v[fluid] += fraction * np.abs(v[fluid]).max() * np.random.default_rng(seed).standard_normal(v[fluid].shape)
    return ds


def unflagged(ds, monkeypatch, **kw):
    """The same analysis without the flag."""
    with monkeypatch.context() as m:
        m.setattr(noise, "THRESHOLD", np.inf)
        return mpsshear.wall_shear(ds, **kw)


def test_the_flag_is_soft_below_surface_offset_and_named_in_the_cf_attributes():
    assert st.FLAGS["noise_dominated"] == st.NOISE_DOMINATED == 8
    assert st.FLAGS["surface_offset"] == st.SURFACE_OFFSET == 9
    assert st.FLAGS["too_few_neighbors"] == st.FAILED == st.TOO_FEW == 10
    assert list(st.FLAGS) == ["ok", "behind_wall", "poor_normal", "fallback_radius", "fallback_constrained",
                              "balance_unknown", "no_curvature", "under_resolved", "noise_dominated",
                              "surface_offset", "too_few_neighbors", "rank_deficient", "assumption_violated", "no_fluid",
                              "off_surface", "bad_input", "no_pressure"]  # no_pressure: pressure_status only
    res = mpsshear.wall_shear(synthetic.couette_channel(10))
    attrs = res["status"].attrs
    meanings = attrs["flag_meanings"].split()
    assert dict(zip(meanings, attrs["flag_values"].tolist()))["noise_dominated"] == 8
    np.testing.assert_array_equal(attrs["flag_values"], np.arange(len(meanings)))
    assert noise.THRESHOLD == pytest.approx(1 / 9)


def test_rule_on_a_constructed_output():
    """std_error > |rate| / 9 (norms in 3D): trusted estimates raised to noise_dominated, the other soft
    flags superseded, hard flags and NaN standard errors left, an exact zero at rest not flagged."""
    c = noise.THRESHOLD
    out = {"shear_rate": np.array([[1.0], [1.0], [1.0], [1.0], [-2.0], [0.0], [0.0], [1.0]]),
           "std_error": np.array([[1.01 * c], [0.99 * c], [1.01 * c], [5.0], [2.5 * c], [0.0], [1e-12], [np.nan]]),
           "status": np.array([st.OK, st.OK, st.BALANCE_UNKNOWN, st.RANK_DEFICIENT, st.UNDER_RESOLVED,
                               st.OK, st.OK, st.OK], np.int8)}
    got = noise.flag(out)
    np.testing.assert_array_equal(got["status"], [st.NOISE_DOMINATED, st.OK, st.NOISE_DOMINATED, st.RANK_DEFICIENT,
                                                  st.NOISE_DOMINATED, st.OK, st.NOISE_DOMINATED, st.OK])
    assert got["status"].dtype == np.int8
    assert got["shear_rate"] is out["shear_rate"] and got["std_error"] is out["std_error"]  # numbers kept
    # 3D: two tangential components, norms compared: |(3, 4)| = 5, |(0.4, 0.3)| = 0.5 > 5 / 9 is false
    vec = {"shear_rate": np.array([[3.0, 4.0], [3.0, 4.0]]), "std_error": np.array([[0.4, 0.3], [0.48, 0.36]]),
           "status": np.zeros(2, np.int8)}
    np.testing.assert_array_equal(noise.flag(vec)["status"], [st.OK, st.NOISE_DOMINATED])


def test_fires_on_a_noisy_couette_channel_where_the_rule_says_and_keeps_every_number(monkeypatch):
    """Couette at resolution 20 with 0.5 % velocity noise: measured 10 of 32 wall points flagged (the
    std_error of the 32 is 6.4-13 % of the slope); each flagged estimate is the unflagged analysis'
    number, and the summary table's means and extremes are unchanged (soft flags count as trusted)."""
    ds = with_noise(synthetic.couette_channel(20), 0.005, seed=0)
    res = mpsshear.wall_shear(ds)
    plain = unflagged(ds, monkeypatch)
    status, before = res["status"].values[0], plain["status"].values[0]
    rate, std = res["shear_rate"].values[0], res["std_error"].values[0]
    rule = (std > np.abs(rate) / 9) & (before < st.FAILED)
    np.testing.assert_array_equal(status == st.NOISE_DOMINATED, rule)
    assert 0.1 < rule.mean() < 0.9
    np.testing.assert_array_equal(status[~rule], before[~rule])
    np.testing.assert_array_equal(rate, plain["shear_rate"].values[0])
    np.testing.assert_array_equal(std, plain["std_error"].values[0])
    table, table_before = (summary_table(r.rename(body="wall_body")) for r in (res, plain))  # as in shear.nc
    for column in ("shear_rate_mean", "wall_shear_stress_mean", "wall_shear_stress_min", "wall_shear_stress_max",
                   "n_failed"):
        np.testing.assert_array_equal(table[column], table_before[column])
    assert (table["n_ok"] < table_before["n_ok"]).all()


EXACT = [
    lambda: synthetic.poiseuille_channel(20),
    lambda: synthetic.poiseuille_channel(20, t=1.0),
    lambda: synthetic.poiseuille_channel(40, t=0.5),
    lambda: synthetic.couette_channel(20),
    lambda: synthetic.stokes_first_plate(40, t=0.2),
    lambda: synthetic.taylor_couette_annulus(15),
    lambda: synthetic.taylor_couette_annulus(15, t=0.5),
    lambda: synthetic.taylor_couette_annulus(40, omega=50.0, t=0.25),
    lambda: synthetic.poiseuille_channel(20, t=1.0, layout="jittered", jitter=0.2, seed=3),
    lambda: synthetic.pipe_flow(10),  # 3D: norms of the tangential vectors
]


@pytest.mark.parametrize("method", ["compatible", "quadratic"])
@pytest.mark.parametrize("make", EXACT)
def test_never_fires_on_exact_fields(make, method):
    """Exact steady and start-up fields on the lattice / rings (one jittered, one 3D pipe): 0 flagged.
    Measured largest std_error / |rate| of these fits: 2e-12 on the lattice and rings (the residuals
    are round-off), 3.4e-3 jittered (the profile's own misfit), against the threshold 0.11."""
    res = mpsshear.wall_shear(make(), method=method)
    assert not (res["status"].values == st.NOISE_DOMINATED).any()


def test_wall_force_has_no_standard_error_and_never_gets_the_flag():
    res = mpsshear.wall_shear(with_noise(synthetic.couette_channel(20), 0.03, seed=0), method="wall_force")
    assert np.isnan(res["std_error"].values).all()
    assert not (res["status"].values == st.NOISE_DOMINATED).any()


NOISY = [("poiseuille t=1", lambda: synthetic.poiseuille_channel(20, t=1.0)),
         ("taylor-couette t=0.5", lambda: synthetic.taylor_couette_annulus(15, t=0.5)),
         ("couette", lambda: synthetic.couette_channel(20))]


@pytest.mark.parametrize("name, make", NOISY)
def test_ok_estimates_are_within_half_of_the_exact_value_at_3_percent_noise(name, make, monkeypatch):
    """The paper's start-up cases and Couette with 3 % velocity noise, seeds 0-4, the default method:
    every ok estimate within 50 % of the exact value (measured over seeds 0-9: at most 31 % off on
    Poiseuille, 28 % on Taylor-Couette, no Couette estimate left ok), while before the flag 1,286 of
    2,193 Taylor-Couette and 141 of 318 Couette ok estimates were more than 50 % off. The bound is the
    property itself: the flag asks for 3 standard errors within a third of the estimate, and the
    standard errors are honest here (error / std_error has an rms of 1.07-1.18 on these fields)."""
    base = make()
    case = case_of(base)
    over_before = 0
    for seed in range(5):
        ds = with_noise(base, 0.03, seed)
        res, plain = mpsshear.wall_shear(ds), unflagged(ds, monkeypatch)
        body = res["body"].values[0]
        for wall in set(body.tolist()) - {""}:
            sel = body == wall
            err = np.abs(res["shear_rate"].values[0][sel] / analytic.wall_shear_rate(case, wall, float(ds["time"][0])) - 1)
            ok = res["status"].values[0][sel] == st.OK
            assert (err[ok] <= 0.5).all(), f"{name} {wall} seed {seed}: {err[ok].max():.3f}"
            over_before += int(((plain["status"].values[0][sel] == st.OK) & (err > 0.5)).sum())
    assert over_before > 0 or name.startswith("poiseuille")


@pytest.mark.parametrize("method", sorted(set(METHODS) - {"wall_force"}))
def test_every_fit_method_gets_the_flag(method):
    """Applied in one place (estimators.wall_shear) for every method that has a standard error."""
    ds = with_noise(synthetic.couette_channel(20), 0.03, seed=0)
    res = mpsshear.wall_shear(ds, method=method)
    status = res["status"].values[0]
    assert (status == st.NOISE_DOMINATED).any(), np.unique(status)
