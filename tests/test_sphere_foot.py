"""sphere_foot_components (blocks of pairs, no frames formed) against the frames formed explicitly
(continued_frame at each foot normal): distances exact, velocity components to round-off."""

import numpy as np
import pytest

from mpsshear.geometry import base
from mpsshear.geometry.base import continued_frame, sphere_foot_components


@pytest.mark.parametrize("side", [1.0, -1.0, "per pair"])
def test_components_are_those_along_the_continued_frames(side, monkeypatch):
    monkeypatch.setattr(base, "FOOT_BLOCK", 1000)  # several blocks, the last one short
    rng = np.random.default_rng(5)
    n_pairs = 4321
    rel = np.asfortranarray(rng.normal(size=(n_pairs, 3)))
    rel[7] = 0.0  # a sample at the centre: t1 = t0, t2 = 0
    t0 = rng.normal(size=(n_pairs, 3))
    t0 /= np.linalg.norm(t0, axis=1, keepdims=True)
    vel = np.asfortranarray(rng.normal(size=(n_pairs, 3)))
    sd = rng.choice([-1.0, 1.0], n_pairs) if side == "per pair" else side
    radius = rng.uniform(0.5, 2.0, n_pairs)
    d, u = sphere_foot_components(rel, radius, sd, [t0[:, c].copy() for c in range(3)], vel)
    r = np.linalg.norm(rel, axis=1)
    normal = np.reshape(sd, (-1, 1)) * rel / np.where(r > 0, r, 1.0)[:, None]
    frames = continued_frame(t0[:, None, :], normal)
    frames[7] = [t0[7], np.zeros(3)]
    expected = np.einsum("pkd,pd->pk", frames, vel)
    np.testing.assert_array_equal(d, np.asarray(sd) * (r - radius))
    # round-off: a few dozen operations of size |v| each, divided by |t1| >= 0.01 here
    assert np.all(np.linalg.norm(t0 - np.einsum("pd,pd->p", t0, normal)[:, None] * normal, axis=1)[r > 0] > 0.01)
    assert np.abs(u - expected).max() <= 1e-12 * np.abs(vel).max()
    assert np.isfinite(u).all()
