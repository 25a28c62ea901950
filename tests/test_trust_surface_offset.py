"""A declared surface 0.1 to 0.75 spacings off its facing wall row is kept but flagged surface_offset on every
point of that wall, with one warning line (half a spacing off gave -7.9 % on a Poiseuille wall, all ok)."""
import json
import re
import warnings

import numpy as np
import pytest

import mpsshear
from mpsshear import synthetic
from mpsshear.datamodel import case_of
from mpsshear.errors import EstimatorError
from mpsshear.estimators import status as st


def _shifted(ds, wall, shift):
    """``ds`` with the declared surface of walls[wall] moved by ``shift`` spacings along +y (plane) or outwards
    (cylinder radius)."""
    case = case_of(ds)
    spacing = float(case["spacing"])
    surface = case["walls"][wall]["surface"]
    if "plane" in surface:
        surface["plane"]["point"][1] += shift * spacing
    else:
        surface["cylinder"]["radius"] += shift * spacing
    out = ds.copy()
    out.attrs = dict(ds.attrs, case=json.dumps(case))
    return out, spacing


def _run(ds):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = mpsshear.wall_shear(ds)
    return res, [str(w.message) for w in caught if "surface_offset" in str(w.message)]


def test_the_flag_is_soft_above_noise_dominated():
    assert st.SURFACE_OFFSET == st.FLAGS["surface_offset"] == st.NOISE_DOMINATED + 1 == st.FAILED - 1


def test_mps_bottom_plane_half_a_spacing_below_the_row_flags_that_wall_only_and_keeps_its_numbers():
    ds = synthetic.poiseuille_channel(10)
    right = mpsshear.wall_shear(ds)
    res, said = _run(_shifted(ds, 0, -0.5)[0])
    assert said == ["case walls[bottom].surface: its facing wall row lies 0.01 m (0.5 spacings) in front of it, "
                    "expected on it (the solver's wall offset is 0): its estimates are biased, flagged surface_offset; "
                    "move the plane's point to [0.0, 0.0]"]
    body = res["body"].values[0]
    status = res["status"].values[0]
    assert (status[body == "bottom"] == st.SURFACE_OFFSET).all() and (status[body == "top"] == st.OK).all()
    shear = res["wall_shear_stress"].values[0]
    assert np.isfinite(shear).all()
    # the number is kept: the top wall is untouched, the bottom one biased (its plane is half a spacing low)
    np.testing.assert_array_equal(shear[body == "top"], right["wall_shear_stress"].values[0][body == "top"])
    assert not np.allclose(shear[body == "bottom"], right["wall_shear_stress"].values[0][body == "bottom"], rtol=0.01)


def test_sph_plane_at_the_row_centres_is_the_other_convention_used_as_declared():
    """Issue 19.2: SPH rows half a spacing inside, a plane put through the particle centres: that is where
    Akinci-style boundary particles put the surface, one of the two conventions (0 and 0.5 spacings). It was
    flagged surface_offset on every point with advice to move the plane; now it is used as declared, nothing
    flagged, one line saying which convention it is."""
    ds = synthetic.poiseuille_channel(10, wall_style="sph")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = mpsshear.wall_shear(_shifted(ds, 0, -0.5)[0])
    said = [str(w.message) for w in caught if "walls[bottom].surface" in str(w.message)]
    assert said == ["case walls[bottom].surface: its facing wall row lies 0 spacings behind it: wall particles on the "
                    "surface (MPS, Akinci-style boundary particles), not the solver table's 0.5; the surface is used "
                    "as declared"]
    assert not (res["status"].values == st.SURFACE_OFFSET).any()


def test_taylor_couette_inner_radius_off_names_the_radius_the_particles_imply():
    ds = synthetic.taylor_couette_annulus(8)
    res, said = _run(_shifted(ds, 0, 0.3)[0])
    spacing = float(case_of(ds)["spacing"])
    assert len(said) == 1 and said[0].startswith(
        f"case walls[inner].surface: its facing wall row lies {0.3 * spacing:.3g} m (0.3 spacings) behind it")
    assert said[0].endswith("flagged surface_offset; set the cylinder radius to 0.05 m")
    body, status = res["body"].values[0], res["status"].values[0]
    assert (status[body == "inner"] == st.SURFACE_OFFSET).all() and (status[body == "outer"] < st.NOISE_DOMINATED).all()


@pytest.mark.parametrize("shift", [-0.09, 0.09])
def test_below_a_tenth_of_a_spacing_nothing_is_said(shift):
    res, said = _run(_shifted(synthetic.poiseuille_channel(10), 0, shift)[0])
    assert said == [] and not (res["status"].values == st.SURFACE_OFFSET).any()


def test_above_three_quarters_of_a_spacing_it_is_still_refused():
    with pytest.raises(EstimatorError, match=re.escape("(0.8 spacings) in front of it")):
        mpsshear.wall_shear(_shifted(synthetic.poiseuille_channel(10), 0, -0.8)[0])
