"""``radius="auto"``: the search radius of a fit method chosen per wall (body) from the data.

Criterion: a plug-in estimate of the mean squared error of the wall shear rate at each candidate
radius, bias from the fit's next higher-order term and variance from its residuals, as in the
plug-in bandwidth selectors of local polynomial regression (Fan & Gijbels, "Data-driven bandwidth
selection in local polynomial fitting: variable bandwidth and spatial adaptation", J. R. Statist.
Soc. B 57 (1995) 371-394; Fan & Gijbels, *Local Polynomial Modelling and Its Applications*, 1996,
section 4.3). For every candidate radius r the method's fit gives the slope ``b_r``; the same fit
with one more power of d (``d^(order+1)``, the first term the fit lacks: d^3 for ``quadratic``, d^5
for ``compatible``) gives ``b+_r``. The truncation error of ``b_r`` is estimated by ``b_r - b+_r``.
Per body, over its wall particles that fit at every candidate:

    MSE(r) = max(C^2 - 4 var(C), 0) (r / r_0)^(2 order) + V(r)

the error of the wall's MEAN shear rate (what drag and torque integrate). The bias is coherent
along a wall and grows as ``r^order`` (the slope error of the missing ``d^(order+1)`` term), so one
pilot coefficient C is fitted to the wall means of ``b_r - b+_r`` over all candidates at once,
weighted by their noise variance (one noisy difference per radius would decide nothing), and its
square is taken less four times its own noise variance (``BIAS_SIGNIFICANCE``: where the noise
dominates the differences their square is noise, not bias; the candidates' differences are correlated,
nested radii on the same data, and var(C) counts it). The variances are exact for white velocity noise:
every slope is linear in the fluid velocities, ``b_i = sum_j w_ij u_j`` (:func:`mpsshear.estimators.profile.mean_weights`), so the
wall mean has ``V = sigma^2 sum_j (sum_i w_ij / n)^2``, sigma^2 from the fits' residuals, and the mean
difference ``b - b+`` likewise, the overlap of neighbouring wall particles' samples counted as it is.
The body's radius is the candidate with the smallest MSE. Candidates: the method's default radius
times 1, 1.25, 1.5, 1.75, 2, 2.25 (bounds: the default, e.g. 3.6 spacings, to 2.25 times it, 8.1
spacings for ``quadratic``). The radius chosen is in the result's ``radius`` (per wall particle, time)
and attrs ``radius_auto`` (JSON: per snapshot and body, the candidates in spacings, their MSE estimates
[1/s^2] with its two parts ``bias2`` and ``variance``, and which candidates' higher-order fits entered
the pilot: on a lattice that fit needs one more fluid layer than the method's, and a candidate where
it is singular for most of the wall is left out).

Measured (rms over 32 noise draws of the wall-mean error, against the best fixed candidate; 1 % and
3 % noise, compatible and quadratic, both walls): start-up channel (lattice) 1.00-1.31x, start-up
Taylor-Couette resolution 15 at t = 0.5 s 1.00-1.19x (rings), 1.00-1.30x (jittered), resolution 20 at
t = 1.5 s 1.00-1.28x; 28 of the 32 cases within the issue's 1.2x, the four above it all at 3 % noise
(tests/test_compatible_radius.py asserts the resolution-15 rings). Not the default: it assumes white
noise, and on real SPH output, whose errors are coherent (SPlisHSPlasH's oscillating run, PySPH's and
JAX-SPH's near-wall layers), it either keeps the default radius or is worse (SPlisHSPlasH: +26.2 /
+19.7 / +28.0 % against the default's +8.2 / -27.7 / -18.6 % at t = 1 / 1.5 / 2 s), at 2-15 times the
cost.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from mpsshear.estimators import status as st

#: candidate radii as multiples of the method's default radius
FACTORS = (1.0, 1.25, 1.5, 1.75, 2.0, 2.25)
#: the squared pilot bias coefficient is taken less this many squared standard errors of it: a pilot
#: within 2 standard errors of zero is no evidence of bias. Measured over 32 field / method / noise / wall
#: cases (32 draws each): the worst ratio to the best fixed radius is 1.79 / 1.48 / 1.31 / 1.70 with
#: 1 / 1.5 / 2 / 3 (module docstring)
BIAS_SIGNIFICANCE = 2.0


@dataclass(frozen=True)
class AutoRadius:
    """A request for a data-chosen radius: ``base`` [m] the method's default radius; ``spacing`` [m]."""

    base: float
    spacing: float

    @property
    def candidates(self) -> np.ndarray:
        return self.base * np.asarray(FACTORS)

    def __float__(self) -> float:  # where a method needs one number (e.g. a pressure fit's reach)
        return float(self.base)


def higher_order(spec, order: int):
    """The same fit with one more power of d: ``d^(order + 1)`` appended to the basis."""
    basis, power = spec.basis, order + 1

    def plus(d, s):
        design = basis(d, s)
        out = np.empty((design.shape[1] + 1, len(d))).T
        out[:, :-1] = design
        np.power(d, power, out=out[:, -1])
        return out

    return replace(spec, basis=plus)


def curved_points(scene) -> np.ndarray:
    """(M,) bool: wall particles fitted in the cylinder variables (declared cylinders, osculating circles)."""
    out = np.isfinite(scene.circle_radius).copy()
    for b, body in enumerate(scene.bodies):
        if body.surface is not None and body.surface.fit_circle is not None:
            out[scene.body == b] = True
    return out


def choose(scene, spec, auto: AutoRadius, fallback, walls, run, weights) -> dict:
    """Fit at every candidate radius and keep, per body, the one with the smallest estimated MSE.

    The fit is the caller's (this module owns the choice, not the fit): ``run`` is
    :func:`mpsshear.estimators.profile.run`, ``weights`` :func:`mpsshear.estimators.profile.mean_weights`
    (the wall-mean slope as weights on the fluid velocities, and the residual variance)."""
    m = scene.n_walls
    all_walls = np.flatnonzero(~scene.bad) if walls is None else np.asarray(walls)
    curved = curved_points(scene)
    order = np.where(curved, spec.cylinder_order or spec.order, spec.order)  # (M,)
    outs = [run(scene, spec, float(r), fallback, walls) for r in auto.candidates]
    pluses = [None] * len(outs)
    for value in np.unique(order[all_walls]):
        sub = all_walls[order[all_walls] == value]
        plus = higher_order(spec, int(value))
        for i, r in enumerate(auto.candidates):
            res = run(scene, plus, float(r), (), sub)  # no fallback: a singular plus fit is no estimate
            if pluses[i] is None:
                pluses[i] = res
            else:
                for key in ("shear_rate", "status"):
                    pluses[i][key][sub] = res[key][sub]
    m = scene.n_walls
    chosen = np.zeros(m, dtype=int)
    report = {}
    for b, body in enumerate(scene.bodies):
        mine = scene.body == b
        if walls is not None:
            sel = np.zeros(m, bool)
            sel[walls] = True
            mine &= sel
        good = mine.copy()
        for o in outs:
            good &= (o["status"] < st.FAILED) & np.all(np.isfinite(o["std_error"]), axis=1)
        n = int(good.sum())
        if n == 0:
            continue
        radii, diffs, diff_var, var, used, deltas, scales = [], [], [], [], [], [], []
        idx = np.flatnonzero(good)
        for o, p in zip(outs, pluses):
            r = float(np.median(o["radius"][good]))
            radii.append(r)
            per_fluid, sigma2 = weights(scene, spec, idx, o["radius"][idx])
            var.append(float(np.sum(sigma2) * np.sum(per_fluid ** 2)))  # (profile.mean_slope_variance)
            # the higher-order fit where it is regular (on lattices it needs one more layer than the fit)
            both = good & (p["status"] < st.FAILED)
            nb = int(both.sum())
            used.append(nb >= max(2, n // 2))
            k = o["shear_rate"].shape[1]
            if not used[-1]:
                diffs.append(np.zeros(k))
                diff_var.append(np.ones(k))
                deltas.append(np.zeros(len(scene.fluid_velocity)))
                scales.append(np.zeros(k))
                continue
            diffs.append((o["shear_rate"] - p["shear_rate"])[both].mean(axis=0))
            # the noise variance of that mean difference, exactly: the difference is linear in the data too
            ib = np.flatnonzero(both)
            w_fit, _ = weights(scene, spec, ib, o["radius"][ib])
            w_plus, sigma2 = weights(scene, higher_order(spec, int(np.median(order[ib]))), ib, o["radius"][ib])
            diff_var.append(np.maximum(sigma2 * np.sum((w_fit - w_plus) ** 2), 1e-300))
            deltas.append(w_fit - w_plus)
            scales.append(np.sqrt(np.maximum(sigma2, 0.0)))
        radii, diffs, diff_var = np.asarray(radii), np.asarray(diffs), np.asarray(diff_var)
        # the candidates' differences share most of their samples: their noise covariance (c, c, k)
        gram = np.asarray(deltas) @ np.asarray(deltas).T  # (c, c)
        scales = np.asarray(scales)  # (c, k)
        cov = gram[:, :, None] * scales[:, None, :] * scales[None, :, :]
        used = np.asarray(used)
        # the pilot: one coefficient per component, bias(r) = C r^order, fitted to all candidates at once
        # (weighted by the inverse noise variance of each candidate's mean difference)
        basis = (radii / radii[0]) ** float(np.median(order[good]))  # (c,)
        w = np.where(used[:, None], 1.0 / diff_var, 0.0)  # (c, k)
        coef = (np.sum(w * diffs * basis[:, None], axis=0) / np.sum(w * basis[:, None] ** 2, axis=0)
                if used.any() else np.zeros(diffs.shape[1]))
        # C^2 less its own noise variance (an unbiased estimate of the squared bias coefficient, kept >= 0):
        # where noise dominates the differences, their square is noise, not bias. C = sum_c a_c diff_c, and
        # the differences are correlated (nested radii, the same data): var(C) = a^T cov a, not 1 / sum w b^2
        a = w * basis[:, None] / np.maximum(np.sum(w * basis[:, None] ** 2, axis=0), 1e-300)  # (c, k)
        coef_var = np.einsum("ck,cek,ek->k", a, cov, a) if used.any() else 0.0
        bias2 = np.sum(np.maximum(coef ** 2 - BIAS_SIGNIFICANCE ** 2 * coef_var, 0.0)[None, :] * basis[:, None] ** 2,
                       axis=1)
        mse = [float(b2 + v) for b2, v in zip(bias2, var)]
        best = int(np.argmin(mse))
        chosen[mine] = best
        report[body.name] = {"candidates_spacings": [round(float(r / auto.spacing), 4) for r in auto.candidates],
                             "mse": mse, "bias2": [float(b) for b in bias2], "variance": [float(v) for v in var],
                             "chosen_spacings": round(float(auto.candidates[best] / auto.spacing), 4),
                             "bias_from": [bool(u) for u in used],
                             # the pilot bias coefficient per component [1/s] and its noise standard error
                             "pilot": [float(c) for c in np.atleast_1d(coef)],
                             "pilot_std": [float(v) for v in np.sqrt(np.maximum(np.atleast_1d(coef_var), 0.0))]}
    out = {key: np.array(outs[0][key], copy=True) for key in outs[0]}
    for i, o in enumerate(outs):
        pick = chosen == i
        for key in out:
            out[key][pick] = o[key][pick]
    out["auto_report"] = report
    return out
