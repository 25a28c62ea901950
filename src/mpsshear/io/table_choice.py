"""Which solver table reads a file: every table scored on the evidence of the file's array names.

A table's score (no array read) adds 4 per required array (``[sniff] all_of``), 1 per array of the
file the table explains (its field aliases, velocity components, kind field, dropped arrays and
sniff names), 2 when its kind field is there and 3 when the file name fits its pattern. A table is
out (score 0, with the reason) when its sniffing is off, a required array is missing, an excluded
one is present (``none_of``), its velocity/kind arrays have the wrong number of components, or the
file carries a kind-like array (``type``, ``kind``, ``Type``, ``ptype``, ...) that the table does
not read: such a file is never typed by file name or as all one kind.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: array names (lower case, letters and digits only) that mark particle kinds in some solver's files;
#: PySPH's ``tag`` is not one (local/remote/ghost) and JAX-SPH's table names it itself
KIND_LIKE = frozenset({"type", "types", "kind", "kinds", "ptype", "particletype", "particlekind", "parttype",
                       "particletypes"})


def _norm(name: str) -> str:
    return re.sub(r"[^a-z0-9]", "", name.lower())


def kind_like(names) -> list[str]:
    """The names among ``names`` that look like a particle-kind array (see :data:`KIND_LIKE`)."""
    return [n for n in names if _norm(n) in KIND_LIKE]


def known_names(table: dict) -> set[str]:
    """Every array name ``table`` gives a meaning: field aliases, velocity components, its kind
    field, dropped arrays and the sniff lists."""
    sniff = table.get("sniff", {})
    names = {a for aliases in table.get("fields", {}).values() for a in aliases}
    names |= set(table.get("velocity_components", {}).get("names", []))
    names |= set(table.get("drop", [])) | set(sniff.get("all_of", [])) | set(sniff.get("any_of", []))
    field = (table.get("kinds") or {}).get("field")
    if field:
        names.add(field)
    return names


@dataclass(frozen=True)
class Candidate:
    """One table's standing for one file: ``score`` (0: out), ``why`` (what the score is made of,
    or why the table is out)."""

    name: str
    score: int
    why: str


def assess(table: dict, names: list[str], file_name: str, misfit: str | None = None) -> Candidate:
    """Score ``table`` for a file with array ``names`` and ``file_name``; ``misfit`` is why its
    velocity/kind arrays do not fit the arrays' shapes (None when they fit or are not known)."""
    sniff = table.get("sniff", {})
    name = table["name"]
    present = set(names)
    if not sniff.get("enabled", True):
        return Candidate(name, 0, "never chosen by sniffing (use --schema)")
    missing = [n for n in sniff.get("all_of", []) if n not in present]
    if missing:
        return Candidate(name, 0, f"required array {missing[0]!r} missing")
    excluded = [n for n in sniff.get("none_of", []) if n in present]
    if excluded:
        return Candidate(name, 0, f"array {excluded[0]!r} belongs to another solver")
    if misfit:
        return Candidate(name, 0, misfit)
    field = (table.get("kinds") or {}).get("field")
    ignored = [n for n in kind_like(names) if n != field]
    if ignored and field not in present:
        return Candidate(name, 0, f"ignores the kind-like array {ignored[0]!r}")
    known = known_names(table)
    explained = [n for n in names if n in known]
    if not explained:
        return Candidate(name, 0, "explains none of the arrays")
    required = sniff.get("all_of", [])
    value = 4 * len(required) + len(explained)
    parts = [f"explains {len(explained)} of {len(names)} arrays"]
    if required:
        parts.append(f"required {', '.join(repr(n) for n in required)} present")
    if field in present:
        value += 2
        parts.append(f"kind array {field!r}")
    if sniff.get("file_name") and re.search(sniff["file_name"], file_name):
        value += 3
        parts.append("file name fits")
    return Candidate(name, value, "; ".join(parts))


def rank(tables: dict[str, dict], names: list[str], file_name: str, misfits: dict[str, str | None]) -> list[Candidate]:
    """Every table's :class:`Candidate`, best first (ties in name order)."""
    out = [assess(t, names, file_name, misfits.get(n)) for n, t in tables.items()]
    return sorted(out, key=lambda c: (-c.score, c.name))


def winners(ranked: list[Candidate]) -> list[Candidate]:
    """The candidates sharing the best positive score (empty when every table is out)."""
    if not ranked or ranked[0].score <= 0:
        return []
    return [c for c in ranked if c.score == ranked[0].score]


def summary(ranked: list[Candidate]) -> str:
    """One line: the winner and why, and the runner-up (``info`` prints it)."""
    best = winners(ranked)
    if not best:
        return "no table fits: " + "; ".join(f"{c.name}: {c.why}" for c in ranked[:3])
    text = f"{best[0].name} (score {best[0].score}: {best[0].why})"
    if len(best) > 1:
        others = ", ".join(c.name for c in best[1:])
        return text + f"; tied with {others}, taken by name order: choose with --schema {best[0].name}|{others.replace(', ', '|')}"
    rest = [c for c in ranked[1:] if c.score > 0]
    if rest:
        text += f"; next {rest[0].name} (score {rest[0].score})"
    blind = [c for c in ranked if "kind-like" in c.why]
    if blind:
        text += f"; out, as they ignore the kind-like array {blind[0].why.split()[-1]}: {', '.join(c.name for c in blind)}"
    return text
