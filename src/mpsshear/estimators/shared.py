"""The fluid samples the fits of one snapshot share (:func:`shared_samples`): gathered once, handed out again.

The shear fit's first pass (:func:`mpsshear.estimators.profile.run`), the resolution indicator
(:mod:`mpsshear.estimators.resolution`, :data:`INDICATOR_RADIUS`) and, in 3D, the wall pressure's fit
(:mod:`mpsshear.estimators.wall_pressure`, which also gives the wall momentum balance its tangential
pressure gradient) read the same wall points' samples at radii within 4.6 spacings: one gather at the
largest, the others the pairs within their own radius (the search's own distance test on the same
distances, so the same pairs and numbers as a fresh gather). Measured on the a/l0 = 20 sphere (5,027 wall
points): three gathers (3.6, 4.6 and 5.4 spacings; 3.3e5, 7.9e5, 1.4e6 pairs) became one (7.9e5 pairs).
"""

from __future__ import annotations

import numpy as np

from mpsshear.estimators.gather import Samples, gather
from mpsshear.estimators.scene import Scene
from mpsshear.neighbors import take_rows

#: [spacings] the resolution indicator's fit radius (:mod:`mpsshear.estimators.resolution`, measured there):
#: kept here because the shared samples are gathered at least this far (every method runs the indicator)
INDICATOR_RADIUS = 4.6


def _within(samples: Samples, radius: float) -> Samples:
    """The pairs of ``samples`` closer than ``radius`` [m] to their search centre (the same test as the
    search's own, on the same distances: the pairs a search at ``radius`` finds), in their order."""
    keep = np.flatnonzero(samples.distance < radius)
    if len(keep) == len(samples.distance):
        return samples
    return Samples(samples.wall[keep], samples.fluid[keep], samples.d[keep],
                   None if samples.s is None else take_rows(samples.s, keep), take_rows(samples.u, keep),
                   samples.distance[keep], take_rows(samples.displacement, keep), samples.rho[keep])


def shared_samples(scene: Scene, radius, walls: np.ndarray, *, centre: str, tangential: bool):
    """:func:`~mpsshear.estimators.gather.gather` for the fits that share their samples: the shear fit's
    first pass, the resolution indicator and the wall pressure's fit. With one radius (scalar or all
    equal) the samples are gathered once, with their tangential coordinates, at least
    :data:`INDICATOR_RADIUS` spacings far, and kept on the scene (``scene.samples_cache["shared"]``,
    cleared after each snapshot); a fit at a radius within that reach, at the same centre and wall
    points, gets the pairs within its radius (:func:`_within`). The fits only read them."""
    r = np.asarray(radius, dtype=float)
    walls = np.asarray(walls)
    if r.ndim and not (len(r) and bool(np.all(r == r.flat[0]))):
        return gather(scene, radius, walls, centre=centre, tangential=tangential)
    r0 = float(r.flat[0]) if r.size else 0.0
    key = (centre, walls.tobytes())
    kept = scene.samples_cache.get("shared")
    if kept is None or kept[0] != key or kept[1] < r0:
        reach = max(r0, INDICATOR_RADIUS * scene.spacing)
        kept = (key, reach, gather(scene, reach, walls, centre=centre, tangential=True))
        scene.samples_cache["shared"] = kept
    return kept[2] if kept[1] == r0 else _within(kept[2], r0)
