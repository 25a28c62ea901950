"""``paper``: exactly the source paper's estimator, kept for comparison.

Formula: for wall particle i with normal n_i and tangent t_i, over every fluid particle j within
the radius of the wall particle's centre, ``d_j = (x_j - x_i) . n_i`` and
``u_j = (v_j - v_i) . t_i``; fit ``u = a + b d + c d^2`` by unweighted least squares; the wall
shear rate is ``b`` (the slope at the wall particle's centre). Default radius 2.1 spacings.

When it fits: MPS data whose wall surface sits at the wall-particle centres, with disordered fluid
(on a regular lattice at 2.1 spacings it sees only two distinct d and is singular). No fallback:
a rank-deficient fit keeps its (minimum-norm) number, as the paper's did, but is flagged
``rank_deficient``. The velocity is relative to the wall particle's own velocity, so on a rotating
cylinder it measures ``du/dr``, not the rate of strain.
"""

from mpsshear.estimators.profile import FitSpec, basis_quadratic, run

DEFAULT_RADIUS = 2.1  # spacings
DEFAULT_FALLBACK = ()
SPEC = FitSpec(basis=basis_quadratic, slope_column=1, intercept=True, centre="particle", keep_singular=True,
               rcond=1e-15)


def estimate(scene, *, radius, fallback, intercept=None, max_condition=None):
    spec = SPEC if max_condition is None else FitSpec(**{**SPEC.__dict__, "max_condition": max_condition})
    return run(scene, spec, radius, fallback)
