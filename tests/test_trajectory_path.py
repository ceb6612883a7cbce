"""Suture path of seed §5: continuity, derivatives against finite differences, corners."""

import math

from davinci_trajectory.path import check_rotation, PathError, PlacedPath, SuturePath, vee
import numpy as np
import pytest

PARAMS = [(2.0, math.pi), (0.01, 0.008), (0.03, 0.005)]
SEED_R_ALPHA = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]


def interior_points(path, per_subpath=7):
    """Return (s, index) strictly inside each sub-path."""
    out = []
    for sub in path.subpaths:
        for f in np.linspace(0.05, 0.95, per_subpath):
            out.append((sub.s_start + f * sub.length, sub.index))
    return out


@pytest.mark.parametrize('L, rho', PARAMS)
def test_lengths_and_locate(L, rho):
    path = SuturePath(L, rho)
    D = math.sqrt(L * L + 4 * rho * rho)
    assert path.length == pytest.approx(L + 3 * math.pi * rho + 2 * D, rel=1e-14)
    assert [sub.kind for sub in path.subpaths] == ['line', 'semicircle'] * 3
    assert [sub.length for sub in path.subpaths] == pytest.approx(
        [L, math.pi * rho, D, math.pi * rho, D, math.pi * rho], rel=1e-14)
    # Seed eq. 45: s_i = s - sum of the previous lengths.
    for sub in path.subpaths:
        i, u = path.locate(sub.s_start + 0.25 * sub.length)
        assert i == sub.index and u == pytest.approx(0.25 * sub.length, rel=1e-12)
    assert path.locate(-1.0) == (0, 0.0)
    assert path.locate(path.length + 1.0)[0] == 5
    assert path.locate(path.length + 1.0)[1] == pytest.approx(math.pi * rho)


@pytest.mark.parametrize('L, rho', PARAMS)
def test_seed_positions(L, rho):
    """Spot-check r(s) against seed eq. 46 (x, y, z of each sub-path)."""
    path = SuturePath(L, rho)
    D = math.sqrt(L * L + 4 * rho * rho)
    starts = [sub.s_start for sub in path.subpaths]
    u = 0.3
    th = u * math.pi * rho / rho
    expected = [
        (0.0, u * L, rho),
        (rho * (1 - math.cos(th)), L, rho * (1 - math.sin(th))),
        (2 * rho * (1 - u * D / D), L * (1 + u * D / D), rho),
        (rho * (1 - math.cos(th)), 2 * L, rho * (1 - math.sin(th))),
        (2 * rho * (1 - u), L * (2 + u), rho),
        (rho * (1 - math.cos(th)), 3 * L, rho * (1 - math.sin(th))),
    ]
    for sub, exp in zip(path.subpaths, expected):
        local = u * sub.length
        r = path.position(starts[sub.index] + local)
        np.testing.assert_allclose(r, exp, atol=1e-12 * max(L, rho))


@pytest.mark.parametrize('L, rho', PARAMS)
def test_continuity_at_junctions(L, rho):
    path = SuturePath(L, rho)
    scale = max(L, rho)
    for i in range(5):
        end = path.evaluate_local(i, path.subpaths[i].length)
        start = path.evaluate_local(i + 1, 0.0)
        np.testing.assert_allclose(end.r, start.r, atol=1e-12 * scale)
        # Orientation is continuous too (with R4 = Ry(-pi - theta)).
        np.testing.assert_allclose(end.R, start.R, atol=1e-12)
    # Just either side of a junction through the global API.
    for s in path.junctions:
        eps = 1e-9 * path.length
        np.testing.assert_allclose(path.position(s - eps), path.position(s + eps),
                                   rtol=0.0, atol=2.5 * eps + 1e-12 * scale)


@pytest.mark.parametrize('L, rho', PARAMS)
def test_derivatives_match_finite_differences(L, rho):
    path = SuturePath(L, rho)
    h = 1e-6 * path.length
    for s, index in interior_points(path):
        pt = path.evaluate(s)
        assert pt.index == index
        lo, hi = path.evaluate(s - h), path.evaluate(s + h)
        np.testing.assert_allclose(pt.dr, (hi.r - lo.r) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(pt.ddr, (hi.dr - lo.dr) / (2 * h), atol=1e-6 / rho)
        np.testing.assert_allclose(pt.dR, (hi.R - lo.R) / (2 * h), atol=1e-6 / rho)
        # Unit speed parametrisation: |r'| = 1, r' . r'' = 0.
        assert np.linalg.norm(pt.dr) == pytest.approx(1.0, abs=1e-12)
        assert float(pt.dr @ pt.ddr) == pytest.approx(0.0, abs=1e-12 / rho)


@pytest.mark.parametrize('L, rho', PARAMS)
def test_orientations_are_rotations_following_the_seed(L, rho):
    path = SuturePath(L, rho)
    for s, index in interior_points(path):
        R = path.evaluate(s).R
        check_rotation(R, 'R')
    # Seed eqs. 47-48 on the lines, eqs. 49 and 51 on semicircles 2 and 6.
    flip = np.diag([-1.0, 1.0, -1.0])
    for idx, R_exp in ((0, np.eye(3)), (2, flip), (4, np.eye(3))):
        sub = path.subpaths[idx]
        np.testing.assert_array_equal(path.evaluate(sub.s_start + 0.5 * sub.length).R, R_exp)
    for idx in (1, 5):
        sub = path.subpaths[idx]
        th = 0.7
        c, s = math.cos(th), math.sin(th)
        np.testing.assert_allclose(path.evaluate(sub.s_start + th * rho).R,
                                   [[c, 0, -s], [0, 1, 0], [s, 0, c]], atol=1e-12)
    # Semicircle 4: the seed's diagonal (-cos, 1, -cos) and its (2, 0) entry -sin.
    sub = path.subpaths[3]
    th = 0.7
    R4 = path.evaluate(sub.s_start + th * rho).R
    np.testing.assert_allclose(np.diag(R4), [-math.cos(th), 1.0, -math.cos(th)], atol=1e-12)
    assert R4[2, 0] == pytest.approx(-math.sin(th))
    # Along every semicircle the tool frame turns at -1/rho about alpha-y and the tangent
    # is fixed in the tool frame.
    for idx in (1, 3, 5):
        sub = path.subpaths[idx]
        ref = None
        for f in (0.1, 0.5, 0.9):
            pt = path.evaluate(sub.s_start + f * sub.length)
            np.testing.assert_allclose(vee(pt.dR @ pt.R.T), [0, -1 / rho, 0], atol=1e-9 / rho)
            body = pt.R.T @ pt.dr
            ref = body if ref is None else ref
            np.testing.assert_allclose(body, ref, atol=1e-12)


@pytest.mark.parametrize('L, rho', PARAMS)
def test_corner_detection_finds_the_five_junctions(L, rho):
    path = SuturePath(L, rho)
    corners = path.corners()
    assert [c.index for c in corners] == [0, 1, 2, 3, 4]
    np.testing.assert_allclose([c.s for c in corners], path.junctions, rtol=1e-15)
    # Every junction of this suture turns the tangent by a right angle.
    np.testing.assert_allclose([c.angle for c in corners], math.pi / 2, atol=1e-12)
    # A threshold above the turn finds none: detection is from the geometry.
    assert path.corners(threshold_rad=math.pi / 2 + 1e-6) == ()


def test_placement_and_sampling():
    path = SuturePath(2.0, math.pi)
    placed = PlacedPath(path, SEED_R_ALPHA, (-0.15, 0.0, 0.0))
    # Seed eq. 54 at s = 0: r = (0, 0, rho) -> p = (-0.15 + rho, 0, 0).
    np.testing.assert_allclose(placed.position(0.0), [math.pi - 0.15, 0, 0], atol=1e-15)
    s = 3.1
    p, dp, ddp = placed.derivatives(s)
    h = 1e-6
    np.testing.assert_allclose(dp, (placed.position(s + h) - placed.position(s - h)) / (2 * h),
                               atol=1e-7)
    R, dR = placed.orientation(s)
    np.testing.assert_allclose(R, np.array(SEED_R_ALPHA) @ path.evaluate(s).R)
    R_fd = (placed.orientation(s + h)[0] - placed.orientation(s - h)[0]) / (2 * h)
    np.testing.assert_allclose(dR, R_fd, atol=1e-7)
    s_grid, poses, rots = placed.sample_poses(50)
    assert s_grid[0] == 0.0 and s_grid[-1] == path.length
    assert set(path.junctions) <= set(s_grid)
    assert poses.shape == (len(s_grid), 3) and rots.shape == (len(s_grid), 3, 3)
    with pytest.raises(PathError, match='R_alpha'):
        PlacedPath(path, np.diag([1.0, 1.0, -1.0]), (0, 0, 0))
    with pytest.raises(PathError, match='rho'):
        SuturePath(1.0, -1.0)
