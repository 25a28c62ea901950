"""``mpsshear.analyze`` and ``mpsshear analyze``: wall shear and drag for every snapshot of a folder, tables, figures, report.

From Python::

    ds = mpsshear.analyze("run/", out="run-analysis", method="quadratic", jobs=2)

Every snapshot is read and estimated on its own (lazily: one snapshot in memory per worker),
serially or on dask workers (``jobs=N`` starts a LocalCluster on 127.0.0.1, ``scheduler=ADDR``
uses an existing dask.distributed scheduler); the per-snapshot results are concatenated along
``time`` in time order, so a parallel run gives exactly the serial result.

Output folder ``out`` (default ``./mpsshear-out/<name of PATH>``, the file name with its suffix):

- ``shear.nc``: the wall-shear result (dims ``time``, ``wall``, ``axis``) merged with the body
  totals of :func:`mpsshear.drag` (``viscous_force``, ``pressure_force``, ``total_force``, their torques,
  coefficients; ``drag_force`` and ``torque`` are the viscous part), written with h5netcdf, CF attributes;
- ``summary.csv``: per time and body, mean/min/max shear rate [s-1] and stress [Pa] over the
  trusted estimates (status ok or a fallback used), the viscous drag force [N m-1] (``drag_force_*``) and
  torque [N], the viscous / pressure / total split and coefficients, the counts of
  wall, ok, flagged and failed particles (see :func:`summary_table`);
- ``errors.csv`` (when the case names a reference flow): per time, body and quantity (wall shear
  stress, and torque or drag), the analytic start-up value at that snapshot's time (the steady
  value when the times are file numbers, with a warning; column ``analytic_time``), the estimate,
  the error and the relative error; walls found from the particles are matched to the reference
  flow's nearest wall, and a wall that cannot be matched is named in a warning and report.md;
- ``shear.pvd`` and ``shear/shear_NNNN.vtp``: the wall points of each snapshot with their results,
  for ParaView (see :mod:`mpsshear.analysis.paraview`);
- PNG figures and ``report.md``; ``mpsshear-run.json`` is written last and marks the run complete.

``region={"x": (lo, hi)}`` restricts ``summary.csv``, ``errors.csv`` and the drag to the wall points
inside the box; ``shear.nc`` and ``shear.pvd`` keep every wall point. While a run writes into a
folder it holds the folder's lock, and a second run into it refuses.

Re-runs overwrite cleanly: the new outputs are staged in a hidden folder and moved into place
only when all are written, and files of the previous run that this run does not make are
removed; an interrupted run leaves the previous outputs untouched (see
:class:`mpsshear.report.atomic.RunFolder`). A damaged snapshot among good ones is reported
(warning, ``report.md``, the ``skipped`` attribute) and skipped.
"""

from mpsshear.analysis.pipeline import analyze

__all__ = ["analyze"]
