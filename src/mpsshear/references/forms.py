"""The scikit-fem forms of the cylinder-array reference (scalar bases; trial u, test v / q)."""

from __future__ import annotations

from skfem import BilinearForm, Functional, LinearForm
from skfem.helpers import dot, grad


@BilinearForm
def laplace(u, v, w):
    """int grad u . grad v."""
    return dot(grad(u), grad(v))


@BilinearForm
def dx_p(u, q, w):
    """int q d_x u (u velocity component, q pressure test)."""
    return q * u.grad[0]


@BilinearForm
def dy_p(u, q, w):
    """int q d_y u."""
    return q * u.grad[1]


@BilinearForm
def convection(u, v, w):
    """int (w . grad u) v with the advecting velocity (w0, w1)."""
    return (w["w0"] * u.grad[0] + w["w1"] * u.grad[1]) * v


@LinearForm
def unit_load(v, w):
    """int v."""
    return v


@Functional
def unit_functional(w):
    """int 1: the area."""
    return 1.0 + 0.0 * w.x[0]
