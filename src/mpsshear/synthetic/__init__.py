"""Synthetic particle scenes: layouts sampled with exact velocity fields, as data-model Datasets.

Every function returns a one-snapshot Dataset built by :func:`mpsshear.datamodel.snapshot_dataset`
(dims ``time``, ``particle``, ``axis``; ``position`` [m], ``velocity`` [m/s], ``kind``) with the
normalised case dict attached as ``attrs['case']``. Velocities come from :mod:`mpsshear.analytic`
(the one place for exact solutions); walls move rigidly as the case declares.

Layouts (``layout=``):

- ``"lattice"``: a square lattice of spacing ``l0`` (``"rings"`` for annuli: concentric rings with
  near-uniform arc spacing);
- ``"jittered"``: the lattice with every fluid particle moved by a uniform random offset of at most
  ``jitter * l0`` per axis (``jitter`` also applies to ``"lattice"``);
- ``"relaxed"``: random fluid positions relaxed by a few vectorised repulsion iterations (a
  disordered but even layout, like a particle method's after a while).

Walls (``wall_style=``):

- ``"mps"``: one wall row on the surface (kind ``wall``) and two dummy rows behind it (kind
  ``dummy``); the first fluid row is one spacing from the surface. Dataset attr
  ``wall_surface_offset_spacings = 0``.
- ``"sph"``: the surface half a spacing beyond the first of three wall rows, every row of kind
  ``wall``; the first fluid row is half a spacing from the surface. Dataset attr
  ``wall_surface_offset_spacings = 0.5``.

``slip_shift`` [m] moves the effective no-slip position of the sampled flow that far beyond each
declared wall (as a solver's effective wall can sit off its declared surface); the case keeps the
declared geometry.

Defaults are the paper's glycerin (rho = 1260 kg/m^3, mu = 1.412 Pa s), channel H = 0.2 m and
annulus R1 = 0.05 m, R2 = 0.125 m.

One job a module, each importing only those before it: ``lattice.py`` (layout names, jitter,
relaxation), ``layouts.py`` (channel strip and annulus particles), ``cases.py`` (case dicts and
Datasets), ``scenes.py`` (the flows), ``transform.py`` (rotated / translated / rescaled scenes).
Every name is importable from ``mpsshear.synthetic`` as before the split.
"""

from mpsshear.synthetic.cases import GLYCERIN, _case, _extrude, _finish, _plane, _steady_time
from mpsshear.synthetic.lattice import LAYOUTS, WALL_STYLES, _check, _jitter, _relax
from mpsshear.synthetic.layouts import _strip, annulus_layout, channel_layout
from mpsshear.synthetic.scenes import (couette_channel, pipe_flow, poiseuille_channel, stokes_first_plate,
                                       taylor_couette_annulus)
from mpsshear.synthetic.transform import json_case, transform_scene

__all__ = [
    "poiseuille_channel",
    "couette_channel",
    "stokes_first_plate",
    "taylor_couette_annulus",
    "pipe_flow",
    "channel_layout",
    "annulus_layout",
    "transform_scene",
    "GLYCERIN",
]
