"""The one neighbour search: fixed-radius pairs with cKDTree, in periodic boxes, as CSR-like arrays.

One job a module, each importing only those before it:

- ``box.py``: :class:`Box` (periodic boxes, ``make_box``), the minimum image, cKDTree coordinates in a
  box, and the column-wise array helpers (``finite_rows``, ``take_rows``, ``column_min``/``column_max``);
- ``pairs.py``: the queries, :func:`pairs_within` (a :class:`PairList`), :func:`pairs_self` (a point set's
  pairs with itself from one tree), :func:`displacements`, :func:`nearest_distance`, :func:`nearest_k`;
- ``near.py``: :func:`near_mask`, the cheap superset of points near anchors (a cell grid, no tree), and
  :func:`pairs_among`, one search's pairs among a subset of its points at a smaller radius;
- ``spacing.py``: the fluid spacing (:func:`fluid_spacing`) and its check against a declared one
  (:func:`check_spacing`, :func:`spacing_mismatch`, :data:`SPACING_RATIO`).

Every name is importable from ``mpsshear.neighbors`` as before the split.
"""

from mpsshear.neighbors.box import (Box, _frame, _tree_coordinates, column_max, column_min, finite_rows, make_box,
                                    minimum_image, take_rows)
from mpsshear.neighbors.near import _anchor_keys, _dilated_grid, near_mask, pairs_among, pairs_among_groups
from mpsshear.neighbors.pairs import PairList, displacements, nearest_distance, nearest_k, pairs_self, pairs_within
from mpsshear.neighbors.spacing import (SPACING_FULL_FLUID, SPACING_MIN_FLUID, SPACING_RATIO, SPACING_SAMPLE,
                                        SPACING_SPARSE_LOW, check_spacing, fluid_spacing, spacing_mismatch)

__all__ = ["PairList", "Box", "make_box", "pairs_within", "near_mask", "pairs_among", "pairs_among_groups",
           "pairs_self", "nearest_distance", "minimum_image",
           "finite_rows", "column_min", "column_max", "take_rows",
           "displacements", "fluid_spacing", "nearest_k", "check_spacing", "spacing_mismatch", "SPACING_RATIO",
           "SPACING_MIN_FLUID", "SPACING_SAMPLE", "SPACING_FULL_FLUID", "SPACING_SPARSE_LOW"]
