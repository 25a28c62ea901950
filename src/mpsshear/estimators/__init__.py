"""Wall-shear estimators: :func:`wall_shear` and the registry of methods (one module per method).

``METHODS`` maps a method name to its module; every module provides ``DEFAULT_RADIUS`` (in
spacings), ``DEFAULT_FALLBACK`` and ``estimate(scene, *, radius, fallback, intercept, max_condition)``
returning per-wall-particle arrays. The methods, their formulas and when each fits are in their
module docstrings:

- ``paper``: exactly the source paper (kept for comparison);
- ``quadratic``: the paper's regression made robust (surface distance, rigid motion,
  free intercept, fallbacks);
- ``linear``: first order from the nearest fluid layer (a baseline);
- ``weighted``: kernel-weighted quadratic least squares;
- ``lsq2d``: quadratic in normal and tangential coordinates (flows varying along the wall);
- ``wall_force``: summed MPS viscous-Laplacian interactions (the classical baseline);
- ``compatible`` (default): ``quadratic`` with its d^2 term from the wall momentum balance (pressure
  gradient, body force, wall acceleration), which frees a cubic term (developing flows); where a
  term is unknown, ``quadratic``'s number flagged ``balance_unknown``.

Every method's estimate then gets the soft flags decided from the data, the same for all methods:
``under_resolved`` (:mod:`mpsshear.estimators.resolution`) and ``noise_dominated``
(:mod:`mpsshear.estimators.noise`, standard error above 1/9 of the estimate).

A module with ``USES_CONTEXT = True`` also gets ``context={"case", "viscosity", "pressure"}``
(``pressure``: the fluid's (n_fluid,) [Pa] in scene order, or None) and may return
``variables`` (name -> ((M,) or (M, d-1) tangential components, attrs)) and ``attrs`` for the result.
"""

from __future__ import annotations

from mpsshear.estimators.methods import DEFAULT_METHOD, METHODS, method_module
from mpsshear.estimators.wall_shear import wall_shear

__all__ = ["wall_shear", "METHODS", "method_module", "DEFAULT_METHOD"]
