"""Issue 22: how coarse may stored positions be? (particle_checks.RESOLUTION_*_SPACINGS)

The exact steady Poiseuille channel (MPS lattice, and jittered) is shifted by an offset X along both
axes and its positions rounded to float32, as a file storing float32 positions far from the origin
holds them; float32's step at X, in spacings, is the resolution. Per resolution: the worst wall-mean
shear error of each method against the exact 63 Pa (the fail flag of the check switched off, so the
numbers show what the fit does with such data).

Run: ``.venv/bin/python benchmarks/measure_position_resolution.py`` (about 30 s).
"""

import copy
import json
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import warnings  # noqa: E402

import numpy as np  # noqa: E402

from mpsshear import analytic, particle_checks, synthetic  # noqa: E402
from mpsshear.datamodel import case_of, snapshot_dataset  # noqa: E402
from mpsshear.estimators import wall_shear  # noqa: E402


def shifted(ds, offset: float):
    """The scene moved by ``offset`` [m] along x and y, positions stored as float32."""
    case = copy.deepcopy(case_of(ds))
    case["periodic"]["x"] = [v + offset for v in case["periodic"]["x"]]
    for wall in case["walls"]:
        wall["surface"]["plane"]["point"] = [v + offset for v in wall["surface"]["plane"]["point"]]
    case["reference"]["y0"] = case["reference"]["y0"] + offset
    pos = (ds["position"].values[0] + offset).astype(np.float32).astype(float)
    return snapshot_dataset(pos, ds["velocity"].values[0], ds["kind"].values[0], np.inf, attrs=dict(ds.attrs),
                            case=case)


def worst_error(ds, method: str) -> float:
    """The largest |wall-mean stress / exact - 1| over the walls (NaN estimates left out)."""
    res = wall_shear(ds, method=method)
    case = json.loads(res.attrs["case"])
    errs = []
    for name in ("bottom", "top"):
        mine = res["body"].values[0] == name
        exact = analytic.wall_shear_rate(case, name, np.inf) * float(res.attrs["viscosity"])
        errs.append(abs(np.nanmean(res["wall_shear_stress"].values[0][mine]) / exact - 1))
    return max(errs)


def main() -> None:
    particle_checks.RESOLUTION_FAIL_SPACINGS = np.inf  # measure the numbers the check would flag
    warnings.simplefilter("ignore")
    layouts = {"lattice": synthetic.poiseuille_channel(20),
               "jitter 0.2": synthetic.poiseuille_channel(20, layout="jittered", jitter=0.2, seed=1)}
    spacing = case_of(layouts["lattice"])["spacing"]
    print(f"spacing {spacing:g} m; worst wall-mean error [%] per method")
    print(f"{'offset [m]':>10} {'resolution [spacings]':>22} " + " ".join(
        f"{lay + ' ' + m:>22}" for lay in layouts for m in ("compatible", "quadratic")))
    for offset in (0.0, 16.0, 64.0, 256.0, 384.0, 512.0, 768.0, 1024.0, 1536.0, 2048.0, 4096.0, 1e4):
        res = particle_checks.position_resolution(
            (layouts["lattice"]["position"].values[0] + offset).astype(np.float32).astype(float), spacing)
        row = [100 * worst_error(shifted(ds, offset), m) for ds in layouts.values() for m in ("compatible", "quadratic")]
        print(f"{offset:>10g} {res:>22.4f} " + " ".join(f"{v:>22.3f}" for v in row))


if __name__ == "__main__":
    main()
