"""Discrete 1 - cos gust (eq 20 shape, Leahy 2008 defaults) and in-plane components."""
import numpy as np
import pytest

from dispersion.winds.gusts import Gust, discrete_gust, in_plane_components, with_gust


def test_one_minus_cosine_shape():
    z = np.arange(0.0, 2001.0, 1.0)
    w = discrete_gust(z, 1000.0, 9.0, 100.0)
    assert w.max() == pytest.approx(9.0) and z[np.argmax(w)] == 1100.0      # peak a half-wavelength up
    assert w[(z < 1000) | (z > 1200)].max() == 0.0
    assert w[1050] == pytest.approx(4.5)                                    # half amplitude at a quarter wave
    # eq 20: 1 - cos(w t) over one period; here amplitude 2 x (A/2)
    t = np.linspace(0, 1, 11)
    np.testing.assert_allclose(discrete_gust(t * 200.0, 0.0, 2.0, 100.0), 1 - np.cos(2 * np.pi * t), atol=1e-12)


def test_in_plane_components_and_gust_planes():
    along, cross = in_plane_components(10.0, 0.0, 90.0)       # westerly, flying east
    assert along == pytest.approx(10.0) and cross == pytest.approx(0.0, abs=1e-12)
    along, cross = in_plane_components(0.0, -10.0, 90.0)      # northerly, flying east: blows to the right
    assert along == pytest.approx(0.0, abs=1e-12) and cross == pytest.approx(10.0)
    z = np.array([0.0, 75.0, 150.0])
    u, v = with_gust(z, np.zeros(3), np.zeros(3), 45.0, Gust(0.0, 9.0, 75.0, "yaw"))
    a, c = in_plane_components(u, v, 45.0)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)
    np.testing.assert_allclose(c, [0.0, 9.0, 0.0], atol=1e-12)
