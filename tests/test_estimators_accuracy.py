"""Accuracy of the wall-shear estimators on exact fields (mpsshear.analytic), independent of any solver.

Tolerances: the default ``quadratic`` is exact (to round-off, asserted at 1e-8 relative) wherever the
exact profile lies in its fitted family: steady Poiseuille and Couette (quadratic in d) and steady
Taylor-Couette (R u / r linear in (R/r)^2 - 1). Elsewhere the bounds are the measured errors with
a margin, and the convergence orders are asserted.
"""

import json

import numpy as np
import pytest

import mpsshear
from mpsshear import analytic, synthetic
from mpsshear.datamodel import case_of
from mpsshear.estimators import status as st


def rel_errors(ds, wall, **kw):
    """Per-particle relative errors of the shear rate on `wall`, and the statuses."""
    res = mpsshear.wall_shear(ds, **kw)
    case = case_of(ds)
    sel = res["body"].values[0] == wall
    exact = analytic.wall_shear_rate(case, wall, ds["time"].values[0])
    return res["shear_rate"].values[0][sel] / exact - 1.0, res["status"].values[0][sel]


@pytest.mark.parametrize("layout,jitter", [("lattice", 0.0), ("jittered", 0.25), ("relaxed", 0.0)])
@pytest.mark.parametrize("wall_style", ["mps", "sph"])
def test_steady_poiseuille_is_exact(layout, jitter, wall_style):
    ds = synthetic.poiseuille_channel(20, accel=0.5, layout=layout, jitter=jitter, wall_style=wall_style, seed=2)
    for wall in ("bottom", "top"):
        err, status = rel_errors(ds, wall)
        assert np.abs(err).max() < 1e-8
        assert (status == 0).all()


def test_startup_poiseuille_converges_at_second_order():
    errors = []
    for res in (10, 20, 40):
        ds = synthetic.poiseuille_channel(res, t=2.0, layout="jittered", jitter=0.2)
        errors.append(np.abs(rel_errors(ds, "bottom")[0]).max())
    print("start-up Poiseuille t = 2 s, max rel. error at 10/20/40:", errors)
    assert errors[2] < 0.012  # measured 1.0e-2
    order = np.log(errors[0] / errors[2]) / np.log(4)
    assert order > 1.8


def test_couette_with_moving_wall():
    ds = synthetic.couette_channel(20, speed=0.3, layout="jittered", jitter=0.2)
    for wall in ("bottom", "top"):
        err, status = rel_errors(ds, wall)
        assert np.abs(err).max() < 1e-8 and (status == 0).all()
    # the top wall's motion, fitted from its particles instead of declared, gives the same
    ds = synthetic.couette_channel(20, speed=0.3, declare_motion=False)
    assert np.abs(rel_errors(ds, "top")[0]).max() < 1e-8
    # start-up: the moving wall's thin layer, bounded and converging
    e20 = np.abs(rel_errors(synthetic.couette_channel(20, t=2.0), "top")[0]).max()
    e40 = np.abs(rel_errors(synthetic.couette_channel(40, t=2.0), "top")[0]).max()
    assert e40 < 0.012 and e20 / e40 > 3.5  # measured 1.0e-2 at 40, ratio 3.8


@pytest.mark.parametrize("t,bound", [(0.2, 0.10), (1.0, 0.025), (5.0, 0.005)])  # measured 0.085, 0.020, 0.0041
def test_stokes_first_problem_thin_layers(t, bound):
    """Boundary layer 2 sqrt(nu t) = 0.03, 0.067, 0.15 m; spacing 5 mm (resolution 40)."""
    err, status = rel_errors(synthetic.stokes_first_plate(40, speed=0.1, t=t), "plate")
    print(f"Stokes first t = {t}: max rel. error {np.abs(err).max():.2e}")
    assert np.abs(err).max() < bound
    assert (status == 0).all()


def test_taylor_couette_steady_is_exact_at_the_paper_resolutions():
    for res in (15, 37.5, 40):
        ds = synthetic.taylor_couette_annulus(res, omega=5.0)
        errs = {w: np.abs(rel_errors(ds, w)[0]).max() for w in ("inner", "outer")}
        print(f"Taylor-Couette steady, resolution {res}: max rel. error {errs}")
        assert max(errs.values()) < 1e-8


def test_taylor_couette_without_curvature_model_still_within_one_percent_at_40():
    """Plain d-profile (curvature only through the exact distance and rigid motion): <1 % at 40."""
    from mpsshear.estimators import profile, quadratic

    ds = synthetic.taylor_couette_annulus(40, omega=20.0)
    scene_spec = profile.FitSpec(basis=profile.basis_quadratic, slope_column=1, curved=False)
    from mpsshear.estimators.scene import build_scene
    from mpsshear.neighbors import make_box

    case = case_of(ds)
    snap = ds.isel(time=0)
    l0 = case["spacing"]
    scene = build_scene(snap["position"].values, snap["velocity"].values, snap["kind"].values, case, spacing=l0,
                        box=make_box({}, 2), search_radius=8 * l0, wall_offset=0.0)
    out = profile.run(scene, scene_spec, quadratic.DEFAULT_RADIUS * l0, quadratic.DEFAULT_FALLBACK)
    names = np.array([b.name for b in scene.bodies])[scene.body]
    for wall in ("inner", "outer"):
        exact = analytic.wall_shear_rate(case, wall, np.inf)
        err = np.abs(out["shear_rate"][names == wall, 0] / exact - 1).max()
        print(f"Taylor-Couette res 40, plain quadratic in d, {wall}: {err:.2e}")
        assert err < 0.01


def test_taylor_couette_startup_convergence_order():
    """Start-up at t = 1.5 s (the steady part is fitted exactly, the transient is not)."""
    resolutions = np.array([10, 20, 40, 80])
    errs = {"inner": [], "outer": []}
    for res in resolutions:
        ds = synthetic.taylor_couette_annulus(res, omega=5.0, t=1.5)
        for wall in errs:
            errs[wall].append(np.abs(rel_errors(ds, wall)[0]).max())
    for wall, e in errs.items():
        e = np.asarray(e)
        order_all = -np.polyfit(np.log(resolutions), np.log(e), 1)[0]
        order_fine = -np.polyfit(np.log(resolutions[1:]), np.log(e[1:]), 1)[0]
        print(f"Taylor-Couette start-up {wall}: errors {e}, order 10-80 {order_all:.2f}, 20-80 {order_fine:.2f}")
        assert e[2] < 0.01
    # measured (radius 3.6 spacings): inner 2.37 (10-80); outer 1.64 (10-80), 1.81 (20-80), 1.88
    # (40-80): the outer wall's transient is still pre-asymptotic at resolution 10
    assert -np.polyfit(np.log(resolutions), np.log(errs["inner"]), 1)[0] > 1.8
    assert -np.polyfit(np.log(resolutions[1:]), np.log(errs["outer"][1:]), 1)[0] > 1.78
    assert np.log(errs["outer"][2] / errs["outer"][3]) / np.log(2) > 1.8


def test_3d_channel_with_tilted_normal():
    ds = synthetic.poiseuille_channel(12, dimension=3, depth_layers=8)
    angle = 0.6
    rot = np.array([[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]])
    tilted = synthetic.transform_scene(ds, rotation=rot)
    res = mpsshear.wall_shear(tilted)
    exact = analytic.wall_shear_rate(case_of(ds), "bottom", np.inf)
    bottom = res["body"].values[0] == "bottom"
    expected = rot @ np.array([exact, 0.0, 0.0])  # the shear vector along the rotated flow direction
    np.testing.assert_allclose(res["shear_rate"].values[0][bottom], np.tile(expected, (bottom.sum(), 1)),
                               rtol=0, atol=1e-8 * abs(exact))
    np.testing.assert_allclose(res["normal"].values[0][bottom], np.tile(rot[:, 1], (bottom.sum(), 1)), atol=1e-12)
    # the default (compatible) cannot close the balance along the tilted tangent (no periodic axis): quadratic's
    # number, said once per wall (balance_sources), the points ok; compatible by name flags them
    assert (res["status"].values == st.OK).all()
    assert "unknown" in json.loads(res.attrs["balance_sources"])["bottom"]["pressure_gradient"]
    named = mpsshear.wall_shear(tilted, method="compatible")
    assert (named["status"].values == st.BALANCE_UNKNOWN).all()
    np.testing.assert_array_equal(named["shear_rate"].values, res["shear_rate"].values)


def test_3d_rotating_cylinder():
    ds = synthetic.taylor_couette_annulus(10, omega=10.0, dimension=3, depth_layers=3)
    res = mpsshear.wall_shear(ds)
    case = case_of(ds)
    for wall in ("inner", "outer"):
        sel = res["body"].values[0] == wall
        exact = analytic.wall_shear_rate(case, wall, np.inf)
        vec = res["shear_rate"].values[0][sel]
        tangent2d = np.column_stack([res["normal"].values[0][sel][:, 1], -res["normal"].values[0][sel][:, 0]])
        np.testing.assert_allclose(np.einsum("ij,ij->i", vec[:, :2], tangent2d), exact, rtol=1e-8)
        np.testing.assert_allclose(vec[:, 2], 0.0, atol=1e-8 * abs(exact))


@pytest.mark.parametrize("method,bound", [("quadratic", 1e-8), ("weighted", 1e-8), ("lsq2d", 1e-8),
                                          ("linear", 0.03), ("wall_force", 0.25)])
def test_every_method_on_a_jittered_channel(method, bound):
    ds = synthetic.poiseuille_channel(40, layout="jittered", jitter=0.1)
    err, status = rel_errors(ds, "bottom", method=method)
    print(f"{method}: max rel. error {np.abs(err).max():.2e}")
    assert np.abs(err).max() < bound
    assert (status < st.BALANCE_UNKNOWN).all()  # no flag beyond a fallback


def fit_tolerance(condition, coef_norm, count=1):
    """Bound [same units as a coefficient] on the difference of two float64 least-squares solutions of one
    problem: the normal equations lose ``condition**2`` (a QR/SVD solver ``condition``), each sum of ``count``
    terms adds ``count * eps``; the factor 8 covers both solvers and the gather/scaling round-offs."""
    eps = np.finfo(float).eps
    return 8.0 * eps * (np.asarray(condition) ** 2 + count) * coef_norm


def test_paper_method_matches_a_polyfit_loop_where_it_is_regular():
    """'paper' is numerically the source paper: np.polyfit per wall particle, d from its centre.

    The tolerance is derived from the fit's own condition number (the scaled design's, reported in
    ``condition``) and float64 epsilon, never a fixed relative tolerance: an ill-conditioned fit
    differs between machines and BLAS builds by about ``condition**2 * eps``."""
    ds = synthetic.poiseuille_channel(20, layout="jittered", jitter=0.2, seed=7)
    res = mpsshear.wall_shear(ds, method="paper")
    pos = ds["position"].values[0]
    vel = ds["velocity"].values[0]
    kind = ds["kind"].values[0]
    case = case_of(ds)
    l0, length = case["spacing"], case["periodic"]["x"][1]
    fluid = kind == 0
    checked = 0
    for k in range(0, res.sizes["wall"], 5):
        i = res["particle"].values[0, k]
        n = res["normal"].values[0, k]
        radius = res["radius"].values[0, k]
        assert radius == pytest.approx(3.1 * l0)  # the paper's default (module docstring)
        disp = pos[fluid] - pos[i]
        disp[:, 0] -= length * np.round(disp[:, 0] / length)
        near = np.linalg.norm(disp, axis=1) < radius
        d = disp[near] @ n
        u = (vel[fluid][near] - vel[i]) @ np.array([n[1], -n[0]])
        scaled = np.polyfit(d / radius, u, 2)  # the same fit in the estimator's non-dimensional d
        slope = scaled[1] / radius
        tol = fit_tolerance(res["condition"].values[0, k], np.linalg.norm(scaled), near.sum()) / radius
        assert res["status"].values[0, k] == 0 and np.isfinite(res["condition"].values[0, k])
        assert abs(res["shear_rate"].values[0, k] - slope) <= tol
        checked += 1
    assert checked >= 6


def test_lsq2d_handles_flow_varying_along_the_wall():
    """u = (k x y, -k y^2 / 2): divergence free, no slip at y = 0, wall shear rate k x varies along the wall."""
    import json

    ds = synthetic.poiseuille_channel(20, layout="jittered", jitter=0.25, strip_length=0.4, seed=9)
    case = case_of(ds)
    case["periodic"] = {}
    case["reference"] = None
    ds.attrs["case"] = json.dumps(case)
    k = 50.0
    pos = ds["position"].values[0]
    fluid = ds["kind"].values[0] == 0
    ds["velocity"].values[0, fluid] = np.column_stack([k * pos[fluid, 0] * pos[fluid, 1], -k * pos[fluid, 1] ** 2 / 2])
    errors = {}
    for method in ("lsq2d", "quadratic"):
        res = mpsshear.wall_shear(ds, method=method)
        bottom = res["body"].values[0] == "bottom"
        exact = k * res["position"].values[0][bottom][:, 0]
        got = res["shear_rate"].values[0][bottom]
        errors[method] = np.abs(got - exact).max() / np.abs(exact).max()
    print("flow varying along the wall, max error / max shear:", errors)
    assert errors["lsq2d"] < 1e-8
    assert errors["quadratic"] > 1e-3  # the paper's du/dt << du/dn assumption, broken on purpose


@pytest.mark.parametrize("layout", ["rings", "relaxed"])
def test_taylor_couette_without_declared_surfaces_or_motion(layout):
    """PCA normals, osculating circles through the wall rows and the rigid motion fitted from the wall
    particles: exact on rings, as with declared cylinders (compared with the declared case's reference,
    since an undeclared motion leaves the reference wall at rest)."""
    declared = synthetic.taylor_couette_annulus(15, omega=5.0, layout=layout, seed=1)
    bare = synthetic.taylor_couette_annulus(15, omega=5.0, layout=layout, seed=1, declare_surfaces=False,
                                            declare_motion=False)
    res = mpsshear.wall_shear(bare)
    for wall in ("inner", "outer"):
        sel = res["body"].values[0] == wall
        exact = analytic.wall_shear_rate(case_of(declared), wall, np.inf)
        err = np.abs(res["shear_rate"].values[0][sel] / exact - 1).max()
        print(f"Taylor-Couette, {layout}, nothing declared, {wall}: {err:.2e}")
        assert err < 1e-8  # the fluid layout does not matter: the profile is exact


def test_paper_at_the_kernel_radius_on_the_lattice_is_nan_and_flagged():
    """Issue 11: at 2.1 spacings the lattice gives two fluid layers; every 'paper' estimate is NaN,
    flagged rank_deficient, whatever the units (the number of a singular fit depends on them)."""
    from mpsshear.estimators import status as st

    for scale in (1.0, 1e3):
        ds = synthetic.transform_scene(synthetic.poiseuille_channel(20, t=1.0), length_scale=scale)
        l0 = case_of(ds)["spacing"]
        res = mpsshear.wall_shear(ds, method="paper", radius=2.1 * l0)
        assert (res["status"].values == st.RANK_DEFICIENT).all()
        assert np.isnan(res["shear_rate"].values).all()


@pytest.mark.slow
def test_no_ok_estimate_is_more_than_half_off_on_the_solvers_paper_matrix(tmp_path):
    """Issue 11: the reference solver's Poiseuille (resolution 20 and 40, a = 0.5 and 10, both schemes,
    t = 0.5 and 1 s), 'paper' and 'quadratic' without fallback at radii 2.1-4.6 spacings: no estimate
    flagged ok is more than 50 % off the start-up solution (the threshold profile.MAX_CONDITION = 500
    was measured on these runs and resolution 100). Soft-flagged estimates may be: measured 2026-12-22,
    resolution 40, a = 10, scheme=paper, t = 1 s, 'paper' at 2.35 / 2.6 spacings, 3 / 1 fits of condition
    410-490 are 62-156 % off, every one flagged noise_dominated (its standard error says so). And 'paper'
    at its default radius is within 5 % at resolution 40, a = 0.5, t = 1 s (measured 0.4 % / 0.8 %)."""
    import json

    import reference_solver
    from mpsshear.estimators import status as st

    for res_, accel in ((20, 10.0), (40, 10.0), (40, 0.5)):
        for scheme in ("default", "paper"):
            folder = tmp_path / f"r{res_}_{accel}_{scheme}"
            reference_solver.run_scene("poiseuille", resolution=res_, params={"accel": accel, **(
                {"scheme": "paper"} if scheme == "paper" else {})}, t_end=1.0, dt_out=0.5, out_dir=folder,
                progress=False)
            ds = mpsshear.open_series(str(folder)).isel(time=slice(1, None))
            case = json.loads(ds.attrs["case"])
            for method in ("paper", "quadratic"):
                for rs in np.arange(2.1, 4.61, 0.25):
                    res = mpsshear.wall_shear(ds, method=method, radius_spacings=rs, fallback=())
                    for it in range(res.sizes["time"]):
                        for wall in ("bottom", "top"):
                            sel = res["body"].values[it] == wall
                            exact = analytic.wall_shear_rate(case, wall, float(res["time"].values[it]))
                            err = res["shear_rate"].values[it][sel] / exact - 1
                            kept = res["status"].values[it][sel] == st.OK
                            assert np.all(np.abs(err[kept]) <= 0.5), (folder.name, method, rs, it, wall)
            if res_ == 40 and accel == 0.5:
                res = mpsshear.wall_shear(ds.isel(time=[-1]), method="paper")
                for wall in ("bottom", "top"):
                    sel = res["body"].values[0] == wall
                    err = res["shear_rate"].values[0][sel] / analytic.wall_shear_rate(case, wall, 1.0) - 1
                    assert np.abs(err).max() <= 0.05
