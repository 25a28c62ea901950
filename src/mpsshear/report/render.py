"""pyvista renders of particle snapshots, behind a crash-safe probe.

Off-screen VTK rendering needs EGL or OSMesa; without them VTK can abort the whole process
(not raise). So nothing here renders in the calling process: :func:`can_render` runs a tiny
render in a SUBPROCESS (once per process, cached), and :func:`render_particles` hands the arrays
to a subprocess (``python -m mpsshear.report.render IN.npz OUT.png``) that draws the figure. A
crash, a hang (timeout) or a missing library then costs one figure, never the job.

``MPSSHEAR_PYVISTA=0`` turns renders off; ``MPSSHEAR_PYVISTA=1`` skips the probe.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

PROBE_TIMEOUT = 60.0  # s
RENDER_TIMEOUT = 120.0  # s

_PROBE_CODE = """
import sys
import pyvista as pv
pv.OFF_SCREEN = True
plotter = pv.Plotter(off_screen=True, window_size=(64, 64))
plotter.add_mesh(pv.Sphere())
image = plotter.screenshot(sys.argv[1], return_img=True)
plotter.close()
assert image is not None and image.size > 0
print("ok")
"""

_probe_result: tuple[bool, str] | None = None


def probe(timeout: float = PROBE_TIMEOUT) -> tuple[bool, str]:
    """Try one tiny off-screen render in a subprocess; ``(True, "ok")`` or ``(False, reason)``. Cached."""
    global _probe_result
    if _probe_result is not None:
        return _probe_result
    setting = os.environ.get("MPSSHEAR_PYVISTA", "").strip()
    if setting == "0":
        _probe_result = (False, "pyvista renders turned off by MPSSHEAR_PYVISTA=0")
        return _probe_result
    if setting == "1":
        _probe_result = (True, "ok (MPSSHEAR_PYVISTA=1, probe skipped)")
        return _probe_result
    with tempfile.TemporaryDirectory(prefix="mpsshear-probe-") as tmp:
        png = Path(tmp) / "probe.png"
        ok, reason = _run([sys.executable, "-c", _PROBE_CODE, str(png)], timeout)
        if ok and not png.is_file():
            ok, reason = False, "the probe render wrote no image"
    _probe_result = (ok, reason)
    return _probe_result


def can_render() -> bool:
    """Whether pyvista renders work on this machine (see :func:`probe`)."""
    return probe()[0]


def _run(cmd: list[str], timeout: float) -> tuple[bool, str]:
    env = {**os.environ, "PYVISTA_OFF_SCREEN": "true"}
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return False, f"the render subprocess did not finish in {timeout:.0f} s"
    except OSError as error:
        return False, f"the render subprocess could not start: {error}"
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout or "").strip().splitlines()
        detail = tail[-1] if tail else "no message"
        how = f"signal {-proc.returncode}" if proc.returncode < 0 else f"exit status {proc.returncode}"
        return False, f"the render subprocess failed ({how}): {detail}"
    return True, "ok"


def render_particles(
    path: str | os.PathLike,
    position: np.ndarray,
    speed: np.ndarray,
    wall_position: np.ndarray,
    wall_stress: np.ndarray,
    *,
    title: str = "",
    stress_limit: float | None = None,
    timeout: float = RENDER_TIMEOUT,
) -> tuple[Path | None, str]:
    """Render fluid particles coloured by speed [m s-1] and wall particles by stress [Pa] to a PNG.

    ``position`` (N, 2|3) [m], ``speed`` (N,), ``wall_position`` (M, 2|3), ``wall_stress`` (M,);
    ``stress_limit`` [Pa]: the stress colours are clipped to +-it (None: the data's range; see
    :mod:`mpsshear.report.colour_range`). Works for 2D (seen from +z) and 3D (isometric) data, the
    particles centred in the window's part left of the colour bars (:func:`fit_view`). Returns
    ``(path, "ok")``, or ``(None, reason)`` when this machine cannot render; the PNG is written atomically.
    """
    ok, reason = probe()
    if not ok:
        return None, reason
    from mpsshear.report.atomic import atomic_path

    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="mpsshear-render-") as tmp:
        npz = Path(tmp) / "particles.npz"
        np.savez(npz, position=np.asarray(position, float), speed=np.asarray(speed, float),
                 wall_position=np.asarray(wall_position, float), wall_stress=np.asarray(wall_stress, float),
                 title=np.array(title), stress_limit=np.array(np.nan if stress_limit is None else stress_limit))
        with atomic_path(path) as out:
            out_png = out.with_name(out.name + ".png")  # VTK picks the writer by extension
            ok, reason = _run([sys.executable, "-m", "mpsshear.report.render", str(npz), str(out_png)], timeout)
            if ok and out_png.is_file():
                os.replace(out_png, out)
            else:
                out_png.unlink(missing_ok=True)
                if ok:
                    ok, reason = False, "the render subprocess wrote no image"
                raise _RenderFailed(reason)
    return path, "ok"


class _RenderFailed(Exception):
    pass


def render_particles_safe(*args, **kwargs) -> tuple[Path | None, str]:
    """:func:`render_particles`, with a failed render returned as ``(None, reason)``."""
    try:
        return render_particles(*args, **kwargs)
    except _RenderFailed as failure:
        return None, str(failure)


def _as3d(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, float).reshape(len(points), -1)
    if points.shape[1] == 3:
        return points
    return np.column_stack([points, np.zeros(len(points))])


#: the window [pixels]
WINDOW = (1400, 800)
#: the part of the window the particles are fitted into, (x0, y0, x1, y1) as fractions of its
#: width and height from the lower left: left of the colour bars (from 0.69 with their titles),
#: below the title
FREE_REGION = (0.02, 0.04, 0.67, 0.93)
#: the particles' bounding box fills at most this fraction of the free region's width and height
FILL = 0.92


def build_plotter(data) -> "pyvista.Plotter":  # noqa: F821 - pyvista is imported in the subprocess only
    """The off-screen plotter of the arrays in ``data`` (a mapping as written by
    :func:`render_particles`), its camera fitted by :func:`fit_view`."""
    import pyvista as pv

    pv.OFF_SCREEN = True
    position, wall_position = data["position"], data["wall_position"]
    dim = position.shape[1] if position.ndim == 2 else 2
    plotter = pv.Plotter(off_screen=True, window_size=WINDOW)
    plotter.set_background("white")
    fluid = pv.PolyData(_as3d(position))
    fluid["speed [m/s]"] = data["speed"]
    spacing = _spacing(position)
    plotter.add_mesh(fluid, scalars="speed [m/s]", cmap="viridis", point_size=max(2.0, 420.0 * spacing / _extent(position)),
                     render_points_as_spheres=True,
                     scalar_bar_args={**_BAR, "title": "speed [m/s]", "position_x": 0.70})
    limit = float(data["stress_limit"]) if "stress_limit" in data else float("nan")
    if len(wall_position):
        wall = pv.PolyData(_as3d(wall_position))
        wall["wall shear stress [Pa]"] = data["wall_stress"]
        plotter.add_mesh(wall, scalars="wall shear stress [Pa]", cmap="coolwarm",
                         clim=_stress_range(data["wall_stress"], limit if np.isfinite(limit) else None),
                         point_size=max(3.0, 560.0 * spacing / _extent(position)), render_points_as_spheres=True,
                         nan_color="black",
                         scalar_bar_args={**_BAR, "title": "wall shear stress [Pa]", "position_x": 0.84})
    title = str(data["title"])
    if title:
        plotter.add_text(title, position="upper_edge", font_size=12, color="black")
    if dim == 2:
        plotter.view_xy()
        plotter.enable_parallel_projection()
    else:
        plotter.view_isometric()
    points = np.vstack([_as3d(position), _as3d(wall_position)]) if len(wall_position) else _as3d(position)
    fit_view(plotter, points[np.isfinite(points).all(axis=1)])
    return plotter


def _draw(npz: str, png: str) -> None:
    """The subprocess side: draw the particles of ``npz`` into ``png``."""
    plotter = build_plotter(np.load(npz))
    plotter.screenshot(png)
    plotter.close()


def projected_box(plotter, points: np.ndarray) -> np.ndarray:
    """``(x0, y0, x1, y1)`` [pixels from the lower left] of the corners of the bounding box of
    ``points`` (N, 3) [m] as the plotter's camera shows them."""
    renderer = plotter.renderer
    lo, hi = points.min(axis=0), points.max(axis=0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    shown = []
    for corner in corners:  # 8 corners
        renderer.SetWorldPoint(*corner, 1.0)
        renderer.WorldToDisplay()
        shown.append(renderer.GetDisplayPoint()[:2])
    shown = np.asarray(shown)
    return np.r_[shown.min(axis=0), shown.max(axis=0)]


def fit_view(plotter, points: np.ndarray) -> None:
    """Centre the camera on ``points`` (N, 3) [m]: their bounding box, as seen, centred in
    :data:`FREE_REGION` and filling :data:`FILL` of it in the tighter direction. The view
    direction is kept; the zoom and the window centre (a shift of the image) are set."""
    camera = plotter.camera
    camera.SetWindowCenter(0.0, 0.0)
    plotter.reset_camera()
    if not len(points):
        return
    size = np.asarray(WINDOW, float)
    region = np.asarray(FREE_REGION) * np.r_[size, size]
    box = projected_box(plotter, points)
    extent = np.maximum(box[2:] - box[:2], 1e-9)
    camera.zoom(float(FILL * np.min((region[2:] - region[:2]) / extent)))
    box = projected_box(plotter, points)
    # a window centre (wx, wy) moves the image by (-wx, -wy) in normalised viewport units ([-1, 1])
    centre = (box[:2] + box[2:]) / size - 1.0
    target = (region[:2] + region[2:]) / size - 1.0
    camera.SetWindowCenter(*(centre - target))


#: the colour bars: vertical, inside the window with their titles (1400 x 800 pixels)
_BAR = {"color": "black", "vertical": True, "position_y": 0.15, "height": 0.7, "width": 0.05, "n_labels": 5,
        "fmt": "%.3g", "title_font_size": 16, "label_font_size": 14}


def _stress_range(stress: np.ndarray, limit: float | None = None) -> tuple[float, float] | None:
    """Colour range [Pa] of the wall stress: symmetric about 0 when it has both signs, so that the
    diverging map's white is zero stress (and the middle label is 0, not a round-off 1e-10);
    within +-``limit`` [Pa] when given (outliers then show at the ends of the bar)."""
    finite = np.asarray(stress, float)[np.isfinite(stress)]
    if limit is not None:
        finite = np.clip(finite, -limit, limit)
    if not len(finite):
        return None
    lo, hi = float(finite.min()), float(finite.max())
    if lo < 0 < hi:
        m = max(-lo, hi)
        return (-m, m)
    return (lo, hi) if hi > lo else (lo - 0.5 * abs(lo) - 1e-300, hi + 0.5 * abs(hi) + 1e-300)


def _extent(position: np.ndarray) -> float:
    span = np.ptp(position, axis=0) if len(position) else np.ones(1)
    return float(max(span.max(), 1e-12))


def _spacing(position: np.ndarray) -> float:
    if len(position) < 2:
        return 1.0
    from scipy.spatial import cKDTree

    sample = position[:: max(1, len(position) // 2000)]
    distance, _ = cKDTree(position).query(sample, k=2)
    return float(np.median(distance[:, 1]))


if __name__ == "__main__":
    _draw(sys.argv[1], sys.argv[2])
