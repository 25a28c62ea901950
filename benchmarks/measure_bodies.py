"""Every estimator on exact Stokes flows around bodies (issue 18): the table the body work is judged by.

Cases: 2D cylinder in pure strain and in simple shear, 3D Stokes sphere in a stream
(:mod:`mpsshear.synthetic_bodies`: fluid lattice jittered by 0.15 spacing, seed 0), each with MPS-style
walls (a wall row on the surface, two dummy rows inside) and SPH-style walls (three rows from half a
spacing inside), at a / l0 = 5, 10, 20, the surface declared (cylinder / sphere) or not. Every method of
:data:`mpsshear.estimators.METHODS` with its defaults. Figures (:mod:`mpsshear.study.bodies`), in %:
per-point error / max|tau_exact| (median, max), wall points ``ok``, integral of |tau|, torque (2D,
relative to 2 pi mu rate a^2) or viscous drag (3D, against 4 pi mu a U); time per snapshot [s] and
its ratio to a bare cKDTree build + ball query of the wall points at the same radius.

Usage::

    .venv/bin/python benchmarks/measure_bodies.py [--quick] [--write docs/bodies.md --label before]
        [--flows cylinder_strain,cylinder_shear,sphere_stokes] [--methods compatible,quadratic]

``--quick``: a / l0 = 5 and 10 only, the sphere at 5 and 10 (a couple of minutes); the full run takes
the a / l0 = 20 sphere (1.73e5 particles) through every method (about 3 minutes in all). ``--write``
replaces (or adds) the section ``## <label>`` of that markdown file with this run's table.
"""

from __future__ import annotations

import argparse
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from mpsshear.study.bodies import measure
from mpsshear.estimators import METHODS
from mpsshear.synthetic_bodies import BODY_SCENES

RESOLUTIONS = (5, 10, 20)
QUICK_RESOLUTIONS = (5, 10)
STYLES = ("mps", "sph")


def _pct(v, fmt=".1f"):
    """A fraction as a percentage, blank where there is no number."""
    return "" if v is None or not np.isfinite(v) else format(100 * v, fmt)


def rows(flows, methods, resolutions, progress=True):
    """One dict per (flow, style, a/l0, declared, method) with the figures of :func:`measure`."""
    for flow in flows:
        build = BODY_SCENES[flow]
        for style in STYLES:
            for res in resolutions:
                for declared in (True, False):
                    ds = build(res, wall_style=style, declare_surface=declared)
                    for method in methods:
                        t0 = time.perf_counter()
                        fig = measure(ds, method)
                        if progress:
                            print(f"  {flow} {style} a/l0={res} {'declared' if declared else 'undeclared'} {method}: "
                                  f"{time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
                        yield {"flow": flow, "style": style, "resolution": res, "declared": declared,
                               "method": method, "particles": int(ds.sizes["particle"]), **fig}


HEADER = ("| flow | walls | a/l0 | surface | method | median % | max % | ok % | int abs(tau) % | torque/drag % "
          "| s/snapshot | x tree |\n|---|---|---|---|---|---|---|---|---|---|---|---|")


def table(records) -> str:
    lines = [HEADER]
    for r in records:
        head = (f"| {r['flow']} | {r['style']} | {r['resolution']} | {'declared' if r['declared'] else 'none'} "
                f"| {r['method']} |")
        if "error" in r:
            lines.append(f"{head} refused: {r['error'][:140].replace('|', '/')} | | | | | | |")
            continue
        force = r["torque"] if np.isfinite(r["torque"]) else r["drag"]
        ratio = r["seconds"] / r["tree_seconds"] if r["tree_seconds"] > 0 else np.nan
        lines.append(f"{head} {_pct(r['median'], '.2f')} | {_pct(r['max'])} | {_pct(r['ok'], '.0f')} "
                     f"| {_pct(r['abs_integral'], '+.2f')} | {_pct(force, '+.2f')} | {r['seconds']:.3f} "
                     f"| {ratio:.1f} |")
    return "\n".join(lines)


def write_section(path: Path, label: str, body: str) -> None:
    text = path.read_text() if path.exists() else "# Wall shear and forces on bodies in exact Stokes flows\n"
    marker = f"\n## {label}\n"
    section = f"{marker}\n{body}\n"
    if marker in text:
        start = text.index(marker)
        rest = text.find("\n## ", start + len(marker))
        text = text[:start] + section + (text[rest:] if rest >= 0 else "")
    else:
        text = text.rstrip("\n") + "\n" + section
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--flows", default=",".join(BODY_SCENES))
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--write", type=Path)
    parser.add_argument("--label", default="run")
    args = parser.parse_args(argv)
    flows = [f for f in args.flows.split(",") if f]
    methods = [m for m in args.methods.split(",") if m]
    resolutions = QUICK_RESOLUTIONS if args.quick else RESOLUTIONS
    start = time.perf_counter()
    records = list(rows(flows, methods, resolutions))
    out = table(records)
    command = "python benchmarks/measure_bodies.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    meta = (f"`{command.strip()}` ({time.strftime('%Y-%m-%d', time.gmtime())}, {platform.processor() or platform.machine()}, "
            f"{time.perf_counter() - start:.0f} s)")
    print(out)
    print(meta)
    if args.write:
        write_section(args.write, args.label, f"{meta}\n\n{out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
