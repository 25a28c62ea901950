"""``paper``: exactly the source paper's estimator, kept for comparison.

Formula: for wall particle i with normal n_i and tangent t_i, over every fluid particle j within
the radius of the wall particle's centre, ``d_j = (x_j - x_i) . n_i`` and
``u_j = (v_j - v_i) . t_i``; fit ``u = a + b d + c d^2`` by unweighted least squares; the wall
shear rate is ``b`` (the slope at the wall particle's centre).

Default radius 3.1 spacings. The paper's own regression radius is lost (its text reads "within a
pre-stipulated radius (valendo .)": the number did not survive); 2.1 spacings is the MPS kernel
radius, not the regression's, and on a lattice the fluid within 2.1 spacings of a wall particle
lies at two normal distances only (1 and 2 spacings), so the three-parameter fit is singular there.
3.1 spacings is the smallest radius that sees three fluid layers, and it reproduces the paper's
pattern (7.0 / 0.8 / 0.2 % at resolutions 20 / 40 / 100, a = 0.5, t = 1 s; PHYSICS.md section 5).

When it fits: MPS data whose wall surface sits at the wall-particle centres. No fallback: a
singular or ill-conditioned fit gives NaN flagged ``rank_deficient``, as in every method (the
number a singular fit keeps depends on the units, so it must not be read). The velocity is
relative to the wall particle's own velocity, so on a rotating cylinder it measures ``du/dr``,
not the rate of strain.
"""

from mpsshear.estimators.profile import FitSpec, basis_quadratic, run

DEFAULT_RADIUS = 3.1  # spacings (see above: the smallest radius with three fluid layers)
DEFAULT_FALLBACK = ()
SPEC = FitSpec(basis=basis_quadratic, slope_column=1, intercept=True, centre="particle", rcond=1e-15)


def estimate(scene, *, radius, fallback, intercept=None, max_condition=None):
    spec = SPEC if max_condition is None else FitSpec(**{**SPEC.__dict__, "max_condition": max_condition})
    return run(scene, spec, radius, fallback)
