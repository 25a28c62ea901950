"""Remeshing: the fluid particles put back on their initial layout, each node taking the velocity
of its nearest fluid particle carried over by that particle's velocity gradient (remeshed
particle methods: Koumoutsakos 2005, Annu. Rev. Fluid Mech. 37:457; Chaniotis, Poulikakos &
Koumoutsakos 2002, J. Comput. Phys. 182:67, for SPH; the first-order Taylor transfer of Xu,
Stansby & Laurence 2009, J. Comput. Phys. 228:6703, used by ``shifting.py``). 2D.

Why: in a strong shear the lattice rows slide past one another and past the wall rows; after a
few seconds of the paper's hardest channel cases the rows next to the walls lose their order,
and the disordered particles' transverse noise mixes momentum across the channel (README.md,
"Late times"). The scenes' domains are fixed (periodic strips, an annulus), so the initial
layout stays a valid particle distribution for all time.

Each node takes the velocity of its nearest fluid particle, carried over by that particle's
corrected velocity gradient ``G_p`` (exact for linear fields) along the part of the separation
that lies along the particle's velocity (``transfer="streamwise"``):
``u_node = u_p + G_p s``, ``s = (dr . u_p) u_p / |u_p|^2``, ``dr = x_node - x_p``. This is the
identity where the particle sits on its node; in a channel the rows slide along x, where the
flow does not vary, and on the annulus's rings it turns the velocity with the ring (second-order
error ``|u| |dr|^2 / (2 r)``). The part across the stream is the lattice's small wander
(about 0.005 l0 in the channel at a = 5 m/s^2) and is not carried: with the whole separation
(``transfer="gradient"``) the near-wall shear times that wander added a bias that made the
resolution-20 channel 6 % too fast by t = 1 s when remeshed every 10 steps (README.md, "Late
times: remeshing"). ``transfer="none"`` copies the particle's velocity (exact in the channel,
first-order wrong on rings).

A smoothing fit (quadratic moving least squares of the neighbours, support 3 l0) was tried first
and not kept: it smears the start-up boundary layer (first row -0.45 % per remesh at t = 0.5 s,
resolution 20, a = 5), so that remeshing every 10 steps gave 110 % error at 4 s.
"""

from __future__ import annotations

import numpy as np

from .neighbors import Box, nearest


def remeshed_velocity(nodes: np.ndarray, pos: np.ndarray, vel: np.ndarray, grad: np.ndarray, box: Box, *,
                      transfer: str) -> np.ndarray:
    """The velocity (M, 2) [m/s] at the ``nodes`` (M, 2) [m]: for each node, the velocity ``vel``
    (P, 2) [m/s] of the nearest particle of ``pos`` (P, 2) [m] plus its gradient ``grad``
    (P, 2, 2) [1/s] (``grad[p, m, c] = du_m/dx_c``) times the separation (minimum image in
    ``box``): its part along the particle's velocity (``transfer="streamwise"``), all of it
    (``"gradient"``) or none (``"none"``)."""
    j = nearest(pos, nodes, box)
    dr = box.minimum_image(nodes - pos[j])
    if transfer == "none":
        return vel[j].copy()
    if transfer == "streamwise":
        u = vel[j]
        speed2 = np.einsum("nk,nk->n", u, u)
        along = np.where(speed2 > 0, np.einsum("nk,nk->n", dr, u) / np.where(speed2 > 0, speed2, 1.0), 0.0)
        dr = along[:, None] * u
    return vel[j] + np.einsum("nmc,nc->nm", grad[j], dr)
