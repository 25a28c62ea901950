"""One semi-implicit MPS time step (PHYSICS.md section 1) and its stability checks, 2D.

Per step, at most one neighbour search (a Verlet list of cut-off ``r_e + skin``, rebuilt when
some point has moved more than ``skin/2`` relative to the common drift since the last build,
typically every one to three steps, at ``x*``):

1. wall particles get their wall's rigid-body velocity; dummies the no-slip velocity of
   ``wall_velocity`` (boundary.py);
2. explicit viscosity and body force on the fluid: ``u* = u + dt (nu <lap u> + a)``,
   ``x* = x + dt u*``; walls move rigidly to ``t + dt`` (exact rotation/translation);
3. the pressure Poisson equation on fluid and wall particles (pressure.py), source ``source``:
   - ``"standard"`` (Koshizuka & Oka 1996, the paper): ``-<lap p> = rho/dt^2 (n* - n0)/n0``;
   - ``"mixed"`` (Tanaka & Masunaga 2010, J. Comput. Phys. 229): ``-<lap p> = -rho/dt <div u*>
     + gamma rho/dt^2 (n^k - n0)/n0``, a velocity-divergence source with a small number-density
     term that keeps the density from drifting (``gamma`` = 0.05 by default);
   - ``"divergence"``: the mixed source with ``gamma = 0``.
   ``n0`` is each particle's own initial number density (``n0_reference="initial"``; equal to
   the lattice n0 in the channels, it removes the ring-to-ring variation of the annulus) or the
   lattice value (``"lattice"``, the paper). Dummies take the pressure of their nearest wall
   particle.
4. the correction ``u = u* - dt/rho <grad p>``, ``x = x* - dt^2/rho <grad p>`` with the gradient
   of ``gradient`` (``"min"``: Koshizuka et al. 1998, ``phat_i = min_j p_j``; ``"own"``:
   ``phat_i = p_i``), optionally through the corrective matrix of Khayyer & Gotoh (2011, J.
   Comput. Phys. 230) (``corrective=True``), which makes the gradient exact for linear fields on
   a disordered or truncated neighbourhood (by default on the step's start geometry, with the
   repulsion about the local linear pressure: ``gradient_at_start``, ``residual_min``, gradient.py);
5. after the step, a remesh (remesh.py) when the disorder std(n/n0) over the fluid exceeds
   ``remesh_disorder`` (default 0.4 %) or every ``remesh`` steps: the fluid back on its initial
   layout, each node with its nearest particle's velocity carried along the stream.

The step size: ``dt = min(courant l0 / max|u|, diffusion l0^2 / nu, 0.25 sqrt(l0 / |a|))``; the
explicit-viscosity stability limit of this Laplacian on the lattice is ``0.35 l0^2/nu``, so the
default ``diffusion = 0.2`` keeps a factor 1.7.
"""

from __future__ import annotations

import numpy as np

from .boundary import mirror_points, mls_values, wall_velocity
from .kernel import lattice_constants
from .neighbors import nearest, query_pairs
from .gradient import residual_min_gradient
from .operators import (PairGeometry, corrective_matrix, divergence, gradient, laplacian, number_density, separations,
                        velocity_gradient)
from .pressure import PPEPattern, PressureSolver, assemble
from .projection import ExactProjection, ExactSolver
from .remesh import remeshed_velocity
from .shifting import shift_particles
from .viscous import consistent_laplacian

SKIN = 0.3  # Verlet skin, in units of l0


class Simulation:
    """State and stepping of one scene. Arrays: ``pos``, ``vel`` (N, 2) [m, m/s]; ``pressure``,
    ``number_density`` (N,) [Pa, 1]; ``t`` [s]."""

    def __init__(self, scene, options: dict):
        self.scene, self.o = scene, options
        l0 = scene.l0
        self.l0 = l0
        self.r_e = options["re_factor"] * l0
        self.skin = SKIN * l0
        self.n0, self.lam = lattice_constants(l0, self.r_e)
        self.coef = 4.0 / (self.lam * self.n0)  # 2d/(lam n0), d = 2
        self.nu = scene.viscosity / scene.density
        kind = scene.kind
        self.fluid = kind == 0
        self.wallp = kind == 1
        self.dummy = kind == 2
        self.boundary = kind != 0
        self.N = len(kind)
        self.ppe = ~self.dummy
        self.ppe_index = np.full(self.N, -1)
        self.ppe_index[self.ppe] = np.arange(int(self.ppe.sum()))
        self.x0_boundary = scene.pos[self.boundary].copy()
        self.wall_of_boundary = scene.wall_of[self.boundary]
        self.dummy_idx = np.flatnonzero(self.dummy)
        self.dummy_partner = self._dummy_partners()
        self.mirror_factors = {"mirror": (1,), "extrapolate": (1, 2), "rigid": ()}[options["wall_velocity"]]
        self.solver = PressureSolver(options["pressure_solver"], options["closure"])
        if options["projection"] in ("exact", "adjoint", "compatible"):  # projection.py: the PPE matrix is -D G of the operators used
            self.exact_solver = ExactSolver()
            self.column_of = self.ppe_index.copy()
            self.column_of[self.dummy_idx] = self.ppe_index[self.dummy_partner]
        self.shift = options["compressibility"] * 4.0 / self.lam if options["closure"] == "compressibility" else 0.0
        self.builds = 0
        # reference number density: each particle's initial value, or the lattice's
        self._pairs_at(scene.pos, 0.0)
        n_init = number_density(PairGeometry.at(self.I, self.J, scene.pos, scene.box, self.r_e))
        self.n0_ref = n_init if options["n0_reference"] == "initial" else np.full(self.N, self.n0)
        self.t = 0.0
        self.pos = scene.pos.copy()
        self.vel = np.zeros_like(self.pos)
        # the walls move from t = 0 on: their speed counts in the first step's Courant limit
        self._set_wall_velocity(self.pos, self.vel)
        self.pressure = np.zeros(self.N)
        self.number_density = n_init
        self.steps = 0
        self.remeshes = 0

    # ------------------------------------------------------------------ set-up helpers
    def _dummy_partners(self) -> np.ndarray:
        """For each dummy, the index of the nearest wall particle of the same wall (fixed: rigid walls)."""
        s = self.scene
        partner = np.empty(len(self.dummy_idx), dtype=np.int64)
        for k in range(len(s.walls)):  # loop over walls
            w_idx = np.flatnonzero(self.wallp & (s.wall_of == k))
            sel = s.wall_of[self.dummy_idx] == k
            if not sel.any():
                continue
            j = nearest(s.pos[w_idx], s.pos[self.dummy_idx[sel]], s.box)
            partner[sel] = w_idx[j]
        return partner

    def _mirrors(self, pos: np.ndarray, t: float | None = None) -> np.ndarray:
        """Query points (M * len(factors), 2): mirror points of every dummy, per factor.

        Dummies move rigidly with their walls, so with ``t`` [s] given the points are cached by time.
        """
        if not self.mirror_factors:
            return np.empty((0, 2))
        cache = self.__dict__.setdefault("_mirror_cache", {})
        if t is not None and t in cache:
            return cache[t]
        xd = pos[self.dummy_idx]
        wof = self.scene.wall_of[self.dummy_idx]
        pts = np.concatenate([mirror_points(self.scene.walls, wof, xd, f) for f in self.mirror_factors])
        if t is not None:
            if len(cache) > 2:
                cache.clear()
            cache[t] = pts
        return pts

    def _pairs_at(self, pos: np.ndarray, t: float) -> None:
        """Build the Verlet lists: particle pairs, and (data particle, mirror point) pairs."""
        mirrors = self._mirrors(pos, t)
        pts = np.concatenate([pos, mirrors])
        pairs = query_pairs(pts, self.r_e + self.skin, self.scene.box)
        a, b = pairs[:, 0], pairs[:, 1]
        both = b < self.N  # a < b always
        self.I, self.J = a[both], b[both]  # unordered, each pair once
        cross = (a < self.N) & (b >= self.N)
        data, q = a[cross], b[cross] - self.N
        keep = ~self.dummy[data]
        self.mls_data, self.mls_q = data[keep], q[keep]
        self.ppe_pattern = PPEPattern(self.I, self.J, self.ppe_index, int(self.ppe.sum()), pin=self.solver.pin)
        self.built_at = pts.copy()
        self.builds += 1

    def _ensure_pairs(self, pos: np.ndarray, t: float) -> None:
        """Rebuild the Verlet lists unless every point's displacement since the last build lies
        within skin/2 of a common displacement ``c``: then no separation changed by more than
        the skin (``|d_j - d_i| <= |d_j - c| + |d_i - c|``), and a flow that carries everything
        along (a moving wall, a bulk stream) does not force rebuilds. ``c`` is the per-axis
        midrange of the displacements."""
        pts = np.concatenate([pos, self._mirrors(pos, t)])
        d = self.scene.box.minimum_image(pts - self.built_at)
        d -= 0.5 * (d.min(axis=0) + d.max(axis=0))
        # the sum over axes of the largest squares bounds max |d - c|^2
        if (d * d).max(axis=0).sum() > (0.5 * self.skin) ** 2:
            self._pairs_at(pos, t)

    # ------------------------------------------------------------------ physics
    def _set_wall_velocity(self, pos: np.ndarray, vel: np.ndarray) -> None:
        """Set the wall particles' rows of ``vel`` (N, 2) to their wall's rigid-body velocity at ``pos``."""
        w = np.flatnonzero(self.wallp)
        vel[w] = wall_velocity(self.scene.walls, self.scene.wall_of[w], pos[w])

    def boundary_velocity(self, pos: np.ndarray, vel: np.ndarray, t: float | None = None) -> None:
        """Set wall and dummy velocities in ``vel`` (N, 2) in place from the fluid at ``pos``
        (walls and dummies at time ``t`` [s], used to cache their mirror points)."""
        walls = self.scene.walls
        wof = self.scene.wall_of
        self._set_wall_velocity(pos, vel)
        d = self.dummy_idx
        vd = wall_velocity(walls, wof[d], pos[d])
        if self.mirror_factors:
            m = len(d)
            q_pts = self._mirrors(pos, t)
            q, data, dx, r = self._mls_pairs(pos, q_pts)
            v_q = mls_values(q, dx, r, vel[data], len(q_pts), self.r_e, self.l0)
            rel = v_q - wall_velocity(walls, np.tile(wof[d], len(self.mirror_factors)), q_pts)
            bad = ~np.isfinite(rel).all(axis=1)
            rel[bad] = 0.0
            if len(self.mirror_factors) == 1:
                vd = vd - rel[:m]
            else:
                vd = vd - 3.0 * rel[:m] + rel[m:]
        vel[d] = vd

    def _mls_pairs(self, pos: np.ndarray, q_pts: np.ndarray):
        """The (mirror point, data particle) pairs of the Verlet list closer than r_e (a data
        particle may sit exactly on a mirror point): ``q``, ``data`` (P,), ``dx`` = x_data - x_q
        (P, 2) [m] (minimum image) and ``r`` (P,) [m]."""
        dx, r = separations(q_pts, self.mls_q, pos, self.mls_data, self.scene.box)
        near = np.flatnonzero(r < self.r_e)
        return np.take(self.mls_q, near), np.take(self.mls_data, near), np.take(dx, near, axis=0), np.take(r, near)

    def time_step(self) -> float:
        """The stable step [s] for the current state (Courant, diffusion and body-force limits)."""
        o = self.o
        umax = np.sqrt(np.einsum("nk,nk->n", self.vel[~self.dummy], self.vel[~self.dummy]).max(initial=0.0))
        dts = [o["diffusion"] * self.l0**2 / self.nu]
        if umax > 0:
            dts.append(o["courant"] * self.l0 / umax)
        amax = float(np.linalg.norm(self.scene.accel))
        if amax > 0:
            dts.append(0.25 * np.sqrt(self.l0 / amax))
        return float(min(dts))

    def step(self, dt: float) -> None:
        """Advance the state by ``dt`` [s] (one MPS step), then remesh every ``remesh`` steps."""
        self._advance(dt)
        self.steps += 1
        o = self.o
        if (o["remesh"] and self.steps % o["remesh"] == 0) or (o["remesh_disorder"] and self.disorder() > o["remesh_disorder"]):
            self.remesh()

    def _advance(self, dt: float) -> None:
        """One MPS step of ``dt`` [s]: the state (positions, velocities, pressure, time) advanced."""
        s, o = self.scene, self.o
        F = self.fluid
        rho = s.density
        pos, vel = self.pos, self.vel
        self._ensure_pairs(pos, self.t)
        g = PairGeometry.at(self.I, self.J, pos, s.box, self.r_e)
        self.boundary_velocity(pos, vel, self.t)
        lap = consistent_laplacian(g, vel, self.n0) if o["laplacian"] == "consistent" else laplacian(g, vel, self.n0, self.lam)
        u_star = vel.copy()
        u_star[F] += dt * (self.nu * lap[F] + s.accel)
        source = o["source"]
        if source in ("mixed", "divergence") and o["projection"] != "approximate":
            n_k = number_density(g)  # the divergence is taken at x*, in _exact_correction
        elif source in ("mixed", "divergence"):
            div = divergence(g, u_star, self.n0, correction=corrective_matrix(g, self.n0) if o["corrective_divergence"] else None)
            n_k = number_density(g)
        x_star = pos.copy()
        x_star[F] += dt * u_star[F]
        t_new = self.t + dt
        for k, wall in enumerate(s.walls):  # loop over walls: rigid motion
            sel = self.wall_of_boundary == k
            x_star[np.flatnonzero(self.boundary)[sel]] = wall.moved(self.x0_boundary[sel], t_new)
        x_star = s.box.wrap(x_star)
        self._ensure_pairs(x_star, t_new)
        gs = PairGeometry.at(self.I, self.J, x_star, s.box, self.r_e)
        n_star = number_density(gs)
        n0 = self.n0_ref
        if o["projection"] != "approximate":
            n_ref = n_k if source in ("mixed", "divergence") else n_star
            if o["exact_geometry"] == "start":  # D and G where u* was computed; x moves by dt u_new
                A = assemble(g.a, g.b, g.w, self.ppe_index, int(self.ppe.sum()), self.coef, self.shift, pin=True)
                self._exact_correction(dt, g, u_star, x_star, n_ref, A, geometry_positions=pos, n_star=n_star)
            else:
                A = self.ppe_pattern.matrix(gs.pair_values(gs.w, len(self.I)), self.coef, self.shift)
                self._exact_correction(dt, gs, u_star, x_star, n_ref, A, n_star=n_star)
            return
        if source == "standard":
            b = rho / dt**2 * (n_star - n0) / n0
        elif source == "mixed" and o["density_positions"]:  # the density term moves positions only
            b = -rho / dt * div
            b_den = o["gamma"] * rho / dt**2 * (n_k - n0) / n0
        elif source == "mixed":
            b = -rho / dt * div + o["gamma"] * rho / dt**2 * (n_k - n0) / n0
        else:
            b = -rho / dt * div
        A = self.ppe_pattern.matrix(gs.pair_values(gs.w, len(self.I)), self.coef, self.shift)
        p = np.zeros(self.N)
        p[self.ppe] = self.solver.solve(A, b[self.ppe])
        p[self.dummy_idx] = p[self.dummy_partner]
        p_den = None
        if source == "mixed" and o["density_positions"]:
            p_den = np.zeros(self.N)
            p_den[self.ppe] = self.solver.solve(A, b_den[self.ppe], slot=1)
            p_den[self.dummy_idx] = p_den[self.dummy_partner]
        gg = g if o["gradient_at_start"] else gs  # gradient.py: why the step's start
        corr = corrective_matrix(gg, self.n0) if o["corrective"] else None
        if o["residual_min"] or o["repulsion"] != 1.0:  # gradient.py: consistent part + repulsion
            grad = residual_min_gradient(gg, p, self.n0, corr if corr is not None else corrective_matrix(gg, self.n0),
                                         o["repulsion"], o["residual_min"])
        else:
            grad = gradient(gg, p, self.n0, base=o["gradient"], correction=corr)
        if gg is g:
            corr = None
        u_new = u_star
        u_new[F] -= dt / rho * grad[F]
        x_new = x_star
        x_new[F] -= dt * dt / rho * grad[F]
        if p_den is not None:
            # the stored pressure is the one the velocity was corrected with: p_den moves positions
            # only, a numerical potential of size gamma rho l0^2/dt^2 (n - n0)/n0 that at a
            # diffusion-limited step swamps a Stokes flow's pressure (docs/cylinder_array.md)
            x_new[F] -= dt * dt / rho * gradient(gs, p_den, self.n0, base="own", correction=corrective_matrix(gs, self.n0))[F]
        if o["shifting"] > 0:
            shift_particles(gs, x_new, u_new, n_star, fluid=F, moving=~self.dummy, n0=self.n0, n0_ref=self.n0_ref,
                            l0=self.l0, strength=o["shifting"], dt=dt, correction=corr)
        self.pos = s.box.wrap(x_new)
        # stored wall velocity at the stored (moved) wall positions, not at the step's start
        self._set_wall_velocity(self.pos, u_new)
        self.vel = u_new
        self.pressure = p
        self.number_density = n_star
        self.t = t_new

    def remesh(self) -> None:
        """Put the fluid back on its initial positions, each node taking the velocity of its nearest
        fluid particle carried over as ``remesh_transfer`` says (remesh.py)."""
        F, s = self.fluid, self.scene
        self._ensure_pairs(self.pos, self.t)
        self.boundary_velocity(self.pos, self.vel, self.t)  # the dummies' no-slip values enter the gradient
        g = PairGeometry.at(self.I, self.J, self.pos, s.box, self.r_e)
        grad = velocity_gradient(g, self.vel, self.n0, corrective_matrix(g, self.n0))
        self.vel[F] = remeshed_velocity(s.pos[F], self.pos[F], self.vel[F], grad[F], s.box, transfer=self.o["remesh_transfer"])
        self.pos[F] = s.pos[F]
        self._ensure_pairs(self.pos, self.t)
        self.number_density = number_density(PairGeometry.at(self.I, self.J, self.pos, s.box, self.r_e))
        self.remeshes += 1

    def _exact_correction(self, dt: float, gs: PairGeometry, u_star: np.ndarray, x_star: np.ndarray,
                          n_ref: np.ndarray, A_mps, geometry_positions: np.ndarray | None = None,
                          n_star: np.ndarray | None = None) -> None:
        """``projection=exact | adjoint | compatible`` (projection.py) on the geometry ``gs`` (x*, or
        the step's start with ``exact_geometry=start``, whose positions are ``geometry_positions``):
        ``exact``: pressure from ``(1 - beta)(-D G) + beta A_mps`` (or ``-D G`` itself,
        ``exact_solve=gmres``), velocity and positions corrected by the corrected own-form
        gradient ``G`` of the matrix; ``adjoint`` / ``compatible``: ``G = -D^T``, matrix
        ``D D^T + beta A_mps``. Then ``exact_repulsion`` times the residual min-form repulsion of
        gradient.py, the positions-only density correction (``exact_density=positions``), shifting,
        and the state advanced. ``n_ref`` (N,): the density of the source's density term (the
        step's start for ``mixed``; ``x*`` for ``standard``, which then has no divergence term);
        ``n_star`` (N,) the number density at x* (stored, and the positions-only source);
        ``A_mps`` (m, m) the default scheme's (pinned) PPE matrix on ``gs``."""
        s, o = self.scene, self.o
        F, rho, n0 = self.fluid, s.density, self.n0_ref
        corr = corrective_matrix(gs, self.n0)
        compatible = o["projection"] == "compatible"
        ex = ExactProjection(gs, self.n0, corr, self.ppe_index, self.column_of, F, o["exact_adjoint"], compatible)
        source = o["source"]
        gamma = {"mixed": o["gamma"], "divergence": 0.0, "standard": 1.0}[source]
        b = gamma * rho / dt**2 * (n_ref - n0) / n0
        positions_only = o["exact_density"] == "positions" and source != "standard"
        if positions_only:  # the density term's pressure moves the positions only (below)
            b_den = b if n_star is None else gamma * rho / dt**2 * (n_star - n0) / n0
            b = np.zeros(self.N)
        if source != "standard":
            # the divergence sees the dummies at their wall's rigid velocity: with the extrapolated
            # no-slip values (-3 u(d) + u(2d), wall_velocity=extrapolate) the exact projection's
            # response to a near-wall transverse velocity is fed back through the dummies and
            # grows (measured: pressure x10 every 4 steps from the start, Poiseuille a = 5)
            u_div = u_star.copy()
            d = self.dummy_idx
            xg = x_star if geometry_positions is None else geometry_positions
            vw = wall_velocity(s.walls, s.wall_of[d], xg[d])
            if o["exact_dummies"] == "tangential":  # the no-slip profile kept, no normal feedback
                rel = u_star[d] - vw
                for k, wall in enumerate(s.walls):  # loop over walls
                    sel = s.wall_of[d] == k
                    nrm = wall.inward(xg[d][sel])
                    rel[sel] -= np.einsum("nk,nk->n", rel[sel], nrm)[:, None] * nrm
                vw = vw + rel
            if o["exact_dummies"] != "same":
                u_div[d] = vw
            div_rows = ex.divergence_rows(u_div) if compatible else ex.divergence(u_div)[self.ppe]
            b[self.ppe] = b[self.ppe] - rho / dt * div_rows
        if o["projection"] in ("adjoint", "compatible"):  # G = -D^T: an orthogonal projection, M symmetric
            M = (ex.div_div_t() + o["exact_beta"] * A_mps).tocsr()
            pu = self.exact_solver.solve(M, b[self.ppe], A_sym=A_mps, pinned=False)
            grad = np.zeros((self.N, 2))
            grad[F] = ex.adjoint_gradient(pu)
        else:
            M = ex.matrix(A_mps, o["exact_beta"])
            if o["exact_solve"] == "gmres":  # -D G itself, the blend only as preconditioner
                pu = self.exact_solver.solve_exact(ex.matrix(None, 0.0), M, b[self.ppe])
            else:
                pu = self.exact_solver.solve(M, b[self.ppe], A_sym=A_mps, remove_mean=o["exact_remove_mean"])
            grad = np.zeros((self.N, 2))
            grad[F] = ex.fluid_gradient(pu)
        p = pu[self.column_of]
        if o["exact_repulsion"] > 0:
            grad = grad + (residual_min_gradient(gs, p, self.n0, corr, o["exact_repulsion"], True)
                           - gradient(gs, p, self.n0, base="own", correction=corr))
        u_new, x_new = u_star, x_star
        u_new[F] -= dt / rho * grad[F]
        x_new[F] -= dt * dt / rho * grad[F]
        if positions_only:  # MPS's own density correction (MPS matrix, corrected min form), positions only
            p_den = np.zeros(self.N)
            p_den[self.ppe] = self.solver.solve(A_mps, b_den[self.ppe], slot=1)
            p_den[self.dummy_idx] = p_den[self.dummy_partner]
            x_new[F] -= dt * dt / rho * gradient(gs, p_den, self.n0, base="min", correction=corr)[F]
        if o["shifting"] > 0:
            shift_particles(gs, x_new, u_new, number_density(gs), fluid=F, moving=~self.dummy, n0=self.n0,
                            n0_ref=self.n0_ref, l0=self.l0, strength=o["shifting"], dt=dt, correction=corr)
        self.last_exact = ex
        self.pos = s.box.wrap(x_new)
        self._set_wall_velocity(self.pos, u_new)
        self.vel = u_new
        self.pressure = p
        self.number_density = n_star if n_star is not None else number_density(gs)
        self.t = self.t + dt

    def check(self) -> str | None:
        """The reason the state is unusable (NaN, blow-up, particle through a wall), or None."""
        o, s = self.o, self.scene
        F = self.fluid
        if not (np.isfinite(self.vel).all() and np.isfinite(self.pos).all()):
            return "a NaN or infinity appeared in the fluid velocity or position"
        if not np.isfinite(self.pressure).all():
            return "a NaN or infinity appeared in the pressure"
        umax = float(np.sqrt(np.einsum("nk,nk->n", self.vel[F], self.vel[F]).max(initial=0.0)))
        limit = o["velocity_limit"] * s.char_speed
        if umax > limit:
            return f"the fluid speed reached {umax:.4g} m/s, above the limit {limit:.4g} m/s ({o['velocity_limit']:g} x the characteristic {s.char_speed:.4g} m/s)"
        ratio = self.number_density[F] / self.n0_ref[F]
        lo, hi = float(ratio.min(initial=1.0)), float(ratio.max(initial=1.0))
        if lo < o["density_low"] or hi > o["density_high"]:
            return f"the fluid number density left [{o['density_low']:g}, {o['density_high']:g}] x n0 (range {lo:.3f} to {hi:.3f})"
        out = ~s.inside(self.pos[F])
        if out.any():
            return f"{int(out.sum())} fluid particle(s) crossed a wall"
        return None

    def disorder(self) -> float:
        """Spread of the fluid number density: std(n_i/n0_i) over the fluid (dimensionless)."""
        F = self.fluid
        return float(np.std(self.number_density[F] / self.n0_ref[F]))

    def restore(self, t: float, pos: np.ndarray, vel: np.ndarray, pressure: np.ndarray | None) -> None:
        """Resume from a written state at time ``t`` [s] (fluid from the file, walls recomputed)."""
        s = self.scene
        pos = np.array(pos, dtype=float)
        for k, wall in enumerate(s.walls):
            sel = self.wall_of_boundary == k
            pos[np.flatnonzero(self.boundary)[sel]] = wall.moved(self.x0_boundary[sel], t)
        self.pos = s.box.wrap(pos)
        self.vel = np.array(vel, dtype=float)
        if pressure is not None:
            self.pressure = np.array(pressure, dtype=float)
        self.t = float(t)
        self._pairs_at(self.pos, self.t)
        self.number_density = number_density(PairGeometry.at(self.I, self.J, self.pos, s.box, self.r_e))
