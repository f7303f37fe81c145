"""Direction cosines of the trihedron (docs/specification.md §2)."""
import numpy as np
import pytest

from inslab import frames


def _vectors(lat, lon, track):
    up = np.array([np.sin(lat), -np.cos(lat) * np.sin(lon), np.cos(lat) * np.cos(lon)])
    north = np.array([np.cos(lat), np.sin(lat) * np.sin(lon), -np.sin(lat) * np.cos(lon)])
    east = np.array([0.0, -np.cos(lon), -np.sin(lon)])
    xi = np.cos(track) * north + np.sin(track) * east
    eta = np.sin(track) * north - np.cos(track) * east
    return xi, eta, up


@pytest.mark.parametrize("lat,lon,track", [(0.3, 0.7, 1.1), (-1.2, -2.5, -0.4), (1.5, 3.0, 2.9)])
def test_rows_are_the_trihedron_axes(lat, lon, track):
    u = frames.mat_tg(lat, lon, track)
    xi, eta, up = _vectors(lat, lon, track)
    np.testing.assert_allclose(u[0], xi, atol=1e-15)
    np.testing.assert_allclose(u[1], eta, atol=1e-15)
    np.testing.assert_allclose(u[2], up, atol=1e-15)
    np.testing.assert_allclose(u @ u.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(u) == pytest.approx(1.0)  # right-handed
    # north x east = down: the (N, E, up) triad is left-handed, xi x eta = up is right
    np.testing.assert_allclose(np.cross(u[0], u[1]), u[2], atol=1e-15)


def test_angles_round_trip_vectorised():
    rng = np.random.default_rng(3)
    lat = rng.uniform(-1.5, 1.5, 200)
    lon = rng.uniform(-3.1, 3.1, 200)
    trk = rng.uniform(-3.1, 3.1, 200)
    u = frames.mat_tg(lat, lon, trk)
    la, lo, tr = frames.angles_from_mat(u)
    np.testing.assert_allclose(la, lat, atol=1e-13)
    np.testing.assert_allclose(lo, lon, atol=1e-12)
    np.testing.assert_allclose(tr, trk, atol=1e-12)
    np.testing.assert_allclose(frames.third_column(u[..., :, 0], u[..., :, 1]), u[..., :, 2], atol=1e-15)


def test_wrap_pi():
    np.testing.assert_allclose(frames.wrap_pi([3 * np.pi / 2, -3 * np.pi / 2, 0.1]), [-np.pi / 2, np.pi / 2, 0.1])
