"""The wall-row offset convention, measured: where a declared surface lies from its facing wall row.

Solvers put the first row of wall particles either on the wall surface (MPS, Akinci-style boundary
particles: offset 0) or half a spacing behind it (SPH ghost/dummy rows: offset 0.5 spacings). Both
are conventions, and the measured offset of a declared surface is judged against both:
:func:`judge` takes the facing row's median signed distance from the surface and the solver table's
own offset (``wall_surface_offset_spacings``, what the table expects), and says whether the surface
is where one of the conventions puts it (``ok``, or ``other_convention`` when it is not the table's),
off both (``flag``: the estimates are biased, with the move that puts it where the table's
convention does) or a whole row off (``refuse``: dummy rows taken as the wall, a plane one spacing
off). Plain arithmetic; imports nothing of the estimators.
"""

from __future__ import annotations

from dataclasses import dataclass

#: [spacings] the surface beyond the first wall row, by convention, and what each one is
CONVENTIONS = {
    0.0: "wall particles on the surface (MPS, Akinci-style boundary particles)",
    0.5: "the first wall row half a spacing behind the surface (SPH ghost/dummy rows)",
}
#: [spacings] a measured offset this near a convention is that convention: the honest layouts of the tests
#: (MPS rows on the surface, SPH rows half a spacing inside, the real JAX-SPH and PySPH data) measure
#: <= 4e-5 spacings off theirs; a surface half a spacing off both gave -7.9 % (Poiseuille), -4 %
#: (Taylor-Couette inner radius)
MATCH_SPACINGS = 0.1
#: [spacings] a measured offset farther than this from the table's own is refused: a whole row off (the
#: surface one spacing off, dummy rows taken as the wall); above half a spacing, so that the other
#: convention is never refused on float noise
REFUSE_SPACINGS = 0.75


@dataclass(frozen=True)
class RowOffset:
    """What :func:`judge` found for one declared surface.

    ``offset`` [spacings]: how far the surface lies beyond the facing row's median (positive: the row
    is behind the surface, on the wall side); ``convention`` [spacings]: the convention it matches
    (None: neither); ``verdict``: ``ok`` (the table's convention), ``other_convention`` (the other
    one, used as it is), ``flag`` or ``refuse``; ``shift`` [m]: the move of the surface along its
    normal (into the fluid) that puts it where the table's convention does (0 unless flagged or
    refused).
    """

    offset: float
    convention: float | None
    verdict: str
    shift: float


def judge(median_distance: float, spacing: float, table_offset: float) -> RowOffset:
    """Judge a declared surface from ``median_distance`` [m] (the median signed distance of its facing
    wall particles, positive on the fluid side), the particle ``spacing`` [m] and the solver table's
    ``table_offset`` [spacings]."""
    offset = -median_distance / spacing
    shift = median_distance + table_offset * spacing  # the surface to the row + the table's offset
    if abs(offset - table_offset) > REFUSE_SPACINGS:
        return RowOffset(offset, None, "refuse", shift)
    for convention in sorted(CONVENTIONS, key=lambda c: (c != table_offset, c)):
        if abs(offset - convention) <= MATCH_SPACINGS:
            verdict = "ok" if convention == table_offset else "other_convention"
            return RowOffset(offset, convention, verdict, 0.0)
    return RowOffset(offset, None, "flag", shift)


def describe_convention(convention: float) -> str:
    """The words for a convention [spacings] of :data:`CONVENTIONS`."""
    return CONVENTIONS.get(convention, f"the surface {convention:g} spacings beyond the first wall row")
