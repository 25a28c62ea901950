"""Particle layouts of the synthetic scenes: a periodic channel strip between plane walls and an
annulus of concentric rings, with MPS (wall + 2 dummy rows) or SPH (3 wall rows) walls.

Each returns ``(position (N, 2) [m], kind (N,) int8, body (N,) int)`` (body -1 for fluid).
"""

from __future__ import annotations

import numpy as np

from mpsshear.datamodel import DUMMY, FLUID, WALL
from mpsshear.synthetic.lattice import WALL_STYLES, _check, _jitter, _relax


def channel_layout(spacing: float, length: float, y_walls, *, fluid_top: bool = True, layout="lattice",
                   jitter=0.0, wall_style="mps", seed=0):
    """Particles of a periodic strip along x between walls (2D).

    ``y_walls`` lists the wall surfaces' y [m] (one or two, bottom first); with ``fluid_top=False``
    and one wall the fluid above it ends at ``y_walls[1]`` as a free surface. Returns
    ``(position (N, 2) [m], kind (N,), body (N,) int)`` with body the index into ``y_walls`` for wall
    and dummy particles and -1 for fluid.
    """
    _check(layout, wall_style, jitter)
    rng = np.random.default_rng(seed)
    nx = max(int(round(length / spacing)), 1)
    xs = (np.arange(nx) + 0.5) * spacing
    offset = WALL_STYLES[wall_style] * spacing
    y_lo = y_walls[0]
    y_hi = y_walls[1]
    # fluid rows: MPS from one spacing off each wall, SPH from half a spacing
    first = spacing - offset  # 1 l0 (mps) or 0.5 l0 (sph)
    n_rows = int(np.floor((y_hi - y_lo - 2 * first) / spacing + 1e-9)) + 1 if fluid_top else \
        int(np.floor((y_hi - y_lo - first) / spacing + 1e-9)) + 1
    ys = y_lo + first + spacing * np.arange(max(n_rows, 0))
    fx, fy = np.meshgrid(xs, ys, indexing="xy")
    fluid = np.column_stack([fx.ravel(), fy.ravel()])
    if layout == "relaxed":
        lo = np.array([0.0, y_lo + 0.6 * first])
        hi = np.array([length, (y_hi - 0.6 * first) if fluid_top else y_hi])
        start = rng.uniform(lo, hi, size=fluid.shape)
        fluid = _relax(start, spacing, np.array([nx * spacing, 1.0]), lo, hi, np.array([True, False]), rng=rng)
    else:
        fluid = _jitter(fluid, jitter, spacing, rng)
    fluid[:, 0] = np.mod(fluid[:, 0], nx * spacing)
    parts, kinds, bodies = [fluid], [np.full(len(fluid), FLUID)], [np.full(len(fluid), -1)]
    walls = [(0, y_lo, -1.0)] + ([(1, y_hi, +1.0)] if fluid_top else [])
    for body, y_surface, outward in walls:
        for row in range(3):
            y = y_surface + outward * (offset + row * spacing)
            parts.append(np.column_stack([xs, np.full(nx, y)]))
            kind = WALL if (row == 0 or wall_style == "sph") else DUMMY
            kinds.append(np.full(nx, kind))
            bodies.append(np.full(nx, body))
    return np.concatenate(parts), np.concatenate(kinds).astype(np.int8), np.concatenate(bodies)


def _strip(height, resolution, strip_length, **layout):
    """(spacing, periodic length, positions, kinds, bodies) of a periodic strip between walls at y = 0 and H.

    The length defaults to 16 spacings and is rounded to whole columns, as the layout is."""
    spacing = height / float(resolution)
    length = strip_length if strip_length is not None else 16 * spacing
    pos, kind, body = channel_layout(spacing, length, [0.0, height], **layout)
    return spacing, max(int(round(length / spacing)), 1) * spacing, pos, kind, body


def annulus_layout(spacing: float, inner_radius: float, outer_radius: float, *, layout="rings", jitter=0.0,
                   wall_style="mps", seed=0):
    """Particles of an annulus centred at the origin (2D): concentric rings of near-uniform arc spacing.

    Returns ``(position (N, 2) [m], kind (N,), body (N,))`` with body 0 = inner wall, 1 = outer wall,
    -1 = fluid.
    """
    _check("rings" if layout == "lattice" else layout, wall_style, jitter)
    rng = np.random.default_rng(seed)
    offset = WALL_STYLES[wall_style] * spacing
    first = spacing - offset

    def ring(r, shift):
        n = max(int(round(2 * np.pi * r / spacing)), 3)
        theta = (np.arange(n) + 0.5 * shift) * 2 * np.pi / n
        return np.column_stack([r * np.cos(theta), r * np.sin(theta)])

    radii = inner_radius + first + spacing * np.arange(int(np.floor((outer_radius - inner_radius - first
                                                                        - 0.5 * spacing) / spacing + 1e-9)) + 1)
    radii = radii[radii <= outer_radius - min(first, 0.5 * spacing) + 1e-12 * outer_radius]
    fluid = np.concatenate([ring(r, k % 2) for k, r in enumerate(radii)]) if len(radii) else np.zeros((0, 2))
    if layout == "relaxed":
        n = len(fluid)
        r = np.sqrt(rng.uniform((inner_radius + 0.6 * first) ** 2, (outer_radius - 0.6 * first) ** 2, n))
        th = rng.uniform(0, 2 * np.pi, n)
        start = np.column_stack([r * np.cos(th), r * np.sin(th)])
        big = np.array([4 * outer_radius, 4 * outer_radius])
        x = _relax(start, spacing, big, -big / 2, big / 2, np.array([False, False]), iterations=30, rng=rng)
        rr = np.hypot(x[:, 0], x[:, 1])
        rc = np.clip(rr, inner_radius + 0.6 * first, outer_radius - 0.6 * first)
        fluid = x * (rc / rr)[:, None]
    else:
        fluid = _jitter(fluid, jitter, spacing, rng)
    parts, kinds, bodies = [fluid], [np.full(len(fluid), FLUID)], [np.full(len(fluid), -1)]
    for body, (radius, outward) in enumerate([(inner_radius, -1.0), (outer_radius, 1.0)]):
        for row in range(3):
            pts = ring(radius + outward * (offset + row * spacing), row % 2)
            parts.append(pts)
            kinds.append(np.full(len(pts), WALL if (row == 0 or wall_style == "sph") else DUMMY))
            bodies.append(np.full(len(pts), body))
    return np.concatenate(parts), np.concatenate(kinds).astype(np.int8), np.concatenate(bodies)
