"""``run_scene``: parameters, the time loop, snapshots, resume and blow-up handling.

Output (through :mod:`reference_solver.writer`): ``<scene>_<NNNN>.vtu`` (arrays ``velocity``,
``kind``, ``pressure``, ``number_density``, ``particle_id``), ``<scene>.pvd``, ``case.json``,
and ``solver.json`` (scene, resolution, every parameter and scheme option, for ``--resume``).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import feasibility
from .errors import SolverError
from .pressure import SingularPressure
from .scenes import ABSENT_MEANS, BUILDERS, PAPER_SCHEME, SCENES, SCHEME_DEFAULTS, default_times
from .solver import Simulation

#: Choices of the string-valued scheme options.
CHOICES = {
    "source": ("standard", "mixed", "divergence"),
    "gradient": ("min", "own"),
    "wall_velocity": ("mirror", "extrapolate", "rigid"),
    "closure": ("compressibility", "project"),
    "n0_reference": ("initial", "lattice"),
    "pressure_solver": ("auto", "direct", "amg"),
    "scheme": ("default", "paper"),
    "laplacian": ("mps", "consistent"),
    "projection": ("approximate", "exact", "adjoint", "compatible"),
    "exact_dummies": ("rigid", "tangential", "same"),
    "exact_geometry": ("star", "start"),
    "exact_solve": ("blend", "gmres"),
    "exact_density": ("source", "positions"),
    "remesh_transfer": ("gradient", "streamwise", "none"),
}


#: scene parameters that must be positive (a zero divides: viscosity=0 gave a ZeroDivisionError), as the
#: scene builders say it of the geometry
POSITIVE = ("density", "viscosity", "height", "length", "inner_radius", "outer_radius")


def split_params(scene: str, params: dict | None) -> tuple[dict, dict]:
    """(scene parameters, scheme options), defaults filled, values checked; SolverError on a bad key."""
    spec = SCENES[scene]
    scene_p = dict(spec["params"])
    scheme = {**SCHEME_DEFAULTS, **spec.get("scheme", {})}  # a scene's own defaults (cylinder_array's remeshing)
    given = dict(params or {})
    if given.get("scheme", "default") not in CHOICES["scheme"]:
        raise SolverError(f"{scene}: parameter scheme={given['scheme']!r} is unknown: use --param scheme=default or scheme=paper.")
    if given.pop("scheme", "default") == "paper":
        scheme.update(PAPER_SCHEME)
    for key, value in given.items():
        if key in scene_p and isinstance(spec["params"][key], bool):  # a switch (cylinder_array's channel)
            scene_p[key] = _coerce(scene, key, value, spec["params"][key])
        elif key in scene_p:
            scene_p[key] = None if value is None else _finite(scene, key, value)
            if key in POSITIVE and scene_p[key] is not None and not scene_p[key] > 0:
                raise SolverError(f"{scene}: parameter {key}={scene_p[key]} must be positive: give --param "
                                  f"{key}=<positive number>.")
        elif key in scheme:
            default = SCHEME_DEFAULTS[key]
            scheme[key] = _coerce(scene, key, value, default)
        else:
            known = ", ".join(sorted(set(scene_p) | set(scheme) | {"scheme"}))
            raise SolverError(f"{scene}: parameter {key!r} is unknown: use one of {known}.")
    if scheme["closure"] == "compressibility" and scheme["compressibility"] <= 0:
        raise SolverError(f"{scene}: closure=compressibility needs compressibility > 0 (the pure-Neumann pressure equation is singular otherwise): give --param compressibility=0.001 or closure=project.")
    if scheme["re_factor"] <= 1.0:
        raise SolverError(f"{scene}: parameter re_factor={scheme['re_factor']} must exceed 1 (r_e in units of l0; the paper uses 2.1): give --param re_factor=2.1.")
    return scene_p, scheme


def _finite(scene: str, key: str, value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        out = math.nan
    if not math.isfinite(out) or isinstance(value, bool):
        raise SolverError(f"{scene}: parameter {key}={value!r} is not a finite number: give --param {key}=<number>.")
    return out


def _coerce(scene: str, key: str, value, default):
    if isinstance(default, bool):
        if isinstance(value, str):
            if value.lower() in ("1", "true", "yes", "on"):
                return True
            if value.lower() in ("0", "false", "no", "off"):
                return False
            raise SolverError(f"{scene}: parameter {key}={value!r} is not a boolean: give --param {key}=true or false.")
        return bool(value)
    if isinstance(default, str):
        if value not in CHOICES[key]:
            raise SolverError(f"{scene}: parameter {key}={value!r} is unknown: use one of {', '.join(CHOICES[key])}.")
        return value
    try:
        out = type(default)(value)
    except (TypeError, ValueError):
        raise SolverError(f"{scene}: parameter {key}={value!r} is not a number: give --param {key}=<number>.") from None
    if not math.isfinite(out) or (out <= 0 and key not in ("compressibility", "gamma", "shifting", "exact_beta", "exact_repulsion", "exact_adjoint", "remesh", "remesh_disorder")) or out < 0:
        raise SolverError(f"{scene}: parameter {key}={value!r} is out of range: give a positive --param {key}.")
    return out


def _scene_name(scene: str) -> str:
    if scene not in SCENES:
        raise SolverError(f"scene {scene!r} is unknown: use one of {', '.join(SCENES)}.")
    return scene


def _settings(scene: str, resolution: float, scene_p: dict, scheme: dict) -> dict:
    return {"scene": scene, "resolution": resolution, "params": scene_p, "scheme": scheme}


def _write_json_atomic(path: Path, data: dict) -> None:
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _read_state(path: Path, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Positions, velocities (N, 2) and pressure (N,) of a written snapshot, ordered by particle_id."""
    import meshio

    try:
        mesh = meshio.read(str(path))
    except Exception as error:  # meshio raises many types
        raise SolverError(f"cannot resume: {path} cannot be read ({error}): delete it or start without --resume.") from None
    pid = np.asarray(mesh.point_data.get("particle_id", np.arange(len(mesh.points)))).astype(int).ravel()
    if len(pid) != n or np.any(np.sort(pid) != np.arange(n)):
        raise SolverError(f"cannot resume: {path} holds {len(pid)} particles where the scene has {n}: use the same --resolution and --param values, or start without --resume.")
    order = np.argsort(pid)
    vel = mesh.point_data.get("velocity")
    if vel is None:
        raise SolverError(f"cannot resume: {path} has no 'velocity' array: start without --resume.")
    pressure = mesh.point_data.get("pressure")
    return (np.asarray(mesh.points)[order, :2], np.asarray(vel)[order, :2],
            None if pressure is None else np.asarray(pressure).ravel()[order])


def run_scene(
    scene: str,
    *,
    resolution: float | None = None,
    params: dict | None = None,
    t_end: float | None = None,
    dt_out: float | None = None,
    out_dir: str | Path,
    resume: bool = False,
    progress: bool = True,
    force: bool = False,
) -> Path:
    """Run one scene and write its snapshots into ``out_dir``; return ``out_dir`` as a Path.

    ``resolution`` counts l0 across the channel or gap (see :data:`SCENES`); ``params`` holds scene
    parameters and scheme options (``--param K=V``); ``t_end`` and ``dt_out`` in s. With
    ``resume`` the run continues from the last snapshot in ``out_dir`` (same settings required).
    A run whose estimated cost (:mod:`reference_solver.feasibility`, from rest to ``t_end``)
    exceeds the limits is refused before anything is built unless ``force``. ``progress``: a bar
    on a terminal, else a line on stderr every :data:`PROGRESS_SECONDS`.
    Raises SolverError on a bad parameter or an infeasible run, or on a NaN, blow-up or singular
    pressure equation after keeping every snapshot written so far.
    """
    from .writer import SeriesWriter

    scene = _scene_name(scene)
    spec = SCENES[scene]
    resolution = float(spec["resolution"] if resolution is None else resolution)
    if not (math.isfinite(resolution) and resolution > 0):
        raise SolverError(f"{scene}: --resolution {resolution} must be a positive number.")
    scene_p, scheme = split_params(scene, params)
    t_end = float(default_times(scene, resolution, scene_p)[0] if t_end is None else t_end)
    if dt_out is None:  # the scene's own interval, or ten snapshots where it has none (cylinder_array)
        dt_out = spec["dt_out"] if spec["dt_out"] is not None else t_end / 10
    dt_out = float(dt_out)
    if not (math.isfinite(t_end) and t_end > 0):
        raise SolverError(f"{scene}: --t-end {t_end} must be a positive time in seconds.")
    if not (math.isfinite(dt_out) and dt_out > 0):
        raise SolverError(f"{scene}: --dt-out {dt_out} must be a positive time in seconds.")
    cost = feasibility.estimate(scene, resolution, scene_p, scheme, t_end, dt_out)
    feasibility.check(scene, cost, t_end, force)
    built = BUILDERS[scene](resolution, scene_p, scheme["re_factor"])
    out_dir = Path(out_dir)
    check_out_dir(out_dir)
    settings = _settings(scene, resolution, scene_p, scheme)
    settings_path = out_dir / "solver.json"
    if resume and settings_path.exists():
        old = json.loads(settings_path.read_text(encoding="utf-8"))
        if isinstance(old.get("scheme"), dict):  # options added since that run: as that code behaved
            added = {k: ABSENT_MEANS.get(k, v) for k, v in SCHEME_DEFAULTS.items() if k not in old["scheme"]}
            old["scheme"] = {**added, **old["scheme"]}
        if old != json.loads(json.dumps(settings)):
            raise SolverError(f"cannot resume: {settings_path} records other settings than this run's: repeat the original --resolution and --param values, or start without --resume.")
    sim = Simulation(built, scheme)
    writer = None
    try:
        writer = SeriesWriter(out_dir, name=scene, case=built.case, resume=resume)
        _write_json_atomic(settings_path, settings)
        last = writer.last() if resume else None
        if last is not None:
            pos, vel, pressure = _read_state(Path(last[1]), sim.N)
            sim.restore(last[0], pos, vel, pressure)
        else:
            _write(writer, sim)
        _loop(sim, writer, scene, t_end, dt_out, out_dir, progress)
    except OSError as error:  # a full disk, a folder made read-only: the user's to fix, in one line
        kept = _kept(writer, out_dir) if writer is not None else "no snapshot was written"
        again = "run again with --resume" if writer is not None and writer.last() else "run again"
        raise SolverError(f"{scene}: cannot write into {out_dir} ({_reason(error)}): {kept}; free space there "
                          f"(or give another --out) and {again}.") from None
    return out_dir


def _reason(error: OSError) -> str:
    """An OSError's reason without its Python spelling ("No space left on device")."""
    return error.strerror or type(error).__name__


def check_out_dir(out_dir: Path) -> None:
    """SolverError (one line) when ``out_dir`` cannot be a folder: it names a file, or lies under one."""
    if out_dir.exists() and not out_dir.is_dir():
        raise SolverError(f"--out {out_dir} is a file, not a folder: give a folder (new or existing) as --out.")
    for parent in out_dir.parents:
        if parent.exists():
            if not parent.is_dir():
                raise SolverError(f"--out {out_dir} lies under {parent}, which is a file: give a folder path as --out.")
            break
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise SolverError(f"--out {out_dir} cannot be created ({_reason(error)}): give a writable folder as --out.") from None


def _write(writer, sim: Simulation) -> Path:
    s = sim.scene
    return writer.write(sim.t, sim.pos, {
        "velocity": sim.vel,
        "kind": s.kind,
        "pressure": sim.pressure,
        "number_density": sim.number_density,
        "particle_id": np.arange(sim.N),
    })


#: seconds between two progress lines on a stderr that is not a terminal
PROGRESS_SECONDS = 5.0
_clock = time.monotonic  # the progress lines' clock (a test replaces it)


def _loop(sim: Simulation, writer, scene: str, t_end: float, dt_out: float, out_dir: Path, progress: bool) -> None:
    """Step to ``t_end`` [s], writing a snapshot every ``dt_out`` [s]; SolverError on a blow-up or
    a singular pressure equation. Progress: a tqdm bar on a terminal, else (``progress``) one
    line on stderr every :data:`PROGRESS_SECONDS`."""
    from tqdm import tqdm

    eps = 1e-9 * max(dt_out, 1e-300)
    k_out = int(math.floor(sim.t / dt_out + 1e-6)) + 1
    tty = sys.stderr.isatty()
    bar = tqdm(total=round(t_end - sim.t, 6), disable=not (progress and tty), unit="s", desc=scene,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.3f}/{total:.3f} s [{elapsed}<{remaining}]")
    lines = progress and not tty
    t_start, steps = sim.t, 0
    start = last_line = _clock()
    try:
        while sim.t < t_end - eps:
            next_out = min(float(f"{k_out * dt_out:.12g}"), t_end)  # 0.3, not 0.30000000000000004
            # land on the output time in equal steps: a tiny last step would turn the PPE's
            # rho/dt^2 density term into a velocity kick of order 1/dt
            remaining = next_out - sim.t
            dt = remaining / max(1, math.ceil(remaining / sim.time_step() - 1e-9))
            t_before = sim.t
            try:
                sim.step(dt)
            except SingularPressure as error:
                raise SolverError(f"{scene}: the pressure equation became singular at t = {t_before:.6g} s (dt = {dt:.3g} s; {error}): "
                                  f"{_kept(writer, out_dir)}; likely cause: particles isolated from their neighbours by a step too long for the speed "
                                  f"(lower --param courant, now {sim.o['courant']:g}) or a speed the resolution cannot carry (lower it or raise --resolution).") from None
            if next_out - sim.t < eps:
                sim.t = next_out
            steps += 1
            reason = sim.check()
            if reason is not None:
                raise SolverError(f"{scene}: the run blew up at t = {sim.t:.6g} s: {reason}; {_kept(writer, out_dir)}; lower --param courant (now {sim.o['courant']:g}) or --param diffusion (now {sim.o['diffusion']:g}), or raise --resolution.")
            bar.update(sim.t - t_before)
            if sim.t >= next_out - eps:
                _write(writer, sim)
                k_out += 1
            now = _clock() if lines else 0.0
            if lines and now - last_line >= PROGRESS_SECONDS:
                last_line, elapsed = now, now - start
                left = elapsed * (t_end - sim.t) / max(sim.t - t_start, 1e-300)
                print(f"{scene}: t = {sim.t:.6g} of {t_end:g} s, {steps} steps, {elapsed:.0f} s elapsed, about {left:.0f} s left",
                      file=sys.stderr, flush=True)
    finally:
        bar.close()


def _kept(writer, out_dir: Path) -> str:
    kept = writer.last()
    return f"the snapshots up to t = {kept[0]:.6g} s are kept in {out_dir}" if kept else "no snapshot was written"
