"""Type 1 / Type 2 analysis of the five-bar against thesis 5.3.1 and geometry."""

import numpy as np

from crossing.analysis import analyse_crossing, scan_path
from crossing.kinematics import solve_pose
from crossing.path import LinePath
from crossing.singularity import type1_indicator, type2_indicator, uncontrollable_motion


def test_type2_indicator_vanishes_when_links_2_and_3_are_parallel(five_bar):
    kin = solve_pose(five_bar, np.array([0.0, np.sqrt(0.06)]))
    assert abs(type2_indicator(five_bar, kin)) < 1e-12
    assert abs(type1_indicator(five_bar, kin)) > 0.1


def test_uncontrollable_twist_is_normal_to_links_eq_5_26(five_bar):
    """t_s = [-sin psi1, cos psi1] with psi1 the angle of link BC (eq. 5.26)."""
    for xs in (0.0, 0.03):
        # find the singular point on the vertical through xs by scanning
        path = LinePath(np.array([xs, 0.30]), np.array([xs, 0.18]))
        (s,) = scan_path(five_bar, path).crossings
        kin = solve_pose(five_bar, path(s))
        um = uncontrollable_motion(five_bar, kin)
        psi1 = kin.q[0] + kin.q[1]
        ts = np.array([-np.sin(psi1), np.cos(psi1)])
        assert abs(abs(um.t_s @ ts) - 1) < 1e-10
        # n moves C along t_s with both actuators locked
        assert np.allclose(five_bar.S @ um.n, 0, atol=1e-10)
        assert np.allclose(kin.closure_jacobian @ um.n, 0, atol=1e-10)


def test_thesis_line_meets_locus_off_the_printed_point(five_bar):
    """Thesis: the line (0.1, 0.345) -> (-0.1, 0.145) crosses at Cs = (0, 0.245), s = 0.5.

    The singular point on x = 0 is (0, sqrt(0.06)) = (0, 0.2449490), so the line meets
    the locus at s ~ 0.500255, not 0.5 (0.245 is a rounding of sqrt(0.06)).
    """
    path = LinePath(np.array([0.1, 0.345]), np.array([-0.1, 0.145]))
    ana = analyse_crossing(five_bar, path, 1.0)
    assert abs(ana.s_star - 0.500255) < 2e-6
    # the point is singular: the locus of the parallel links BC // DC
    kin = solve_pose(five_bar, ana.point)
    assert abs(type2_indicator(five_bar, kin)) < 1e-11
    # independent geometry: B, C, D collinear
    q1, qB, q2, qD = kin.q
    B = np.array([-0.2 + 0.25 * np.cos(q1), 0.25 * np.sin(q1)])
    D = np.array([0.2 + 0.25 * np.cos(q2), 0.25 * np.sin(q2)])
    C = ana.point
    cross = (C - B)[0] * (D - C)[1] - (C - B)[1] * (D - C)[0]
    assert abs(cross) < 1e-12


def test_indicator_changes_sign_across_the_locus(five_bar):
    above = solve_pose(five_bar, np.array([0.0, 0.30]))
    below = solve_pose(five_bar, np.array([0.0, 0.20]))
    assert type2_indicator(five_bar, above) * type2_indicator(five_bar, below) < 0


def test_indicator_scale_is_size_independent_on_the_paminsa():
    """On the PAMINSA's 31x31 ``[Jc; S]`` the indicator is far from rounding away from the
    locus (the former row-normalised determinant was ~1e-15 there), has a simple
    sign-changing zero at the thesis crossing Ps = (0.25, 0, -0.45, 0), and stays in [-1, 1].
    """
    import crossing

    mech = crossing.build_mechanism(crossing.load_problem("paminsa_thesis"))
    ps = np.array([0.25, 0.0, -0.45, 0.0])
    far = [type2_indicator(mech, solve_pose(mech, ps + [dx, 0, 0, 0])) for dx in (-0.25, 0.05)]
    assert far[0] < -1e-3 and far[1] > 1e-4  # measured -5.2e-3, +1.2e-3
    assert all(abs(v) <= 1 for v in far)
    # simple zero: linear in the distance to the locus (slope 0.0308 1/m, 1e-5 apart)
    h = [1e-3, 1e-4, 1e-5]
    v = [type2_indicator(mech, solve_pose(mech, ps + [d, 0, 0, 0])) for d in h]
    w = [type2_indicator(mech, solve_pose(mech, ps - [d, 0, 0, 0])) for d in h]
    assert all(a > 0 > b for a, b in zip(v, w, strict=True))
    slopes = np.array(v) / np.array(h)
    np.testing.assert_allclose(slopes, slopes[-1], rtol=2e-2)
    assert abs(type2_indicator(mech, solve_pose(mech, ps))) < 1e-12
    assert abs(type1_indicator(mech, solve_pose(mech, ps))) > 1e-3  # -5.2e-3: not Type 1


def test_type2_sign_and_batched_indicators_match_the_indicator():
    """type2_sign (LU only) has the indicator's sign, type2_indicators its values, on poses
    on both sides of the five-bar's and the PAMINSA's locus."""
    import crossing
    from crossing.kinematics import solve_pose
    from crossing.path import LinePath
    from crossing.singularity import type2_indicator, type2_indicators, type2_sign

    for name in ("five_bar_thesis", "paminsa_thesis"):
        p = crossing.load_problem(name)
        m = crossing.build_mechanism(p)
        path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
        kins, q = [], None
        for s in np.linspace(0.0, 1.0, 9):
            kins.append(solve_pose(m, path(s), q))
            q = kins[-1].q
        one = np.array([type2_indicator(m, k) for k in kins])
        assert np.any(one > 0) and np.any(one < 0)
        np.testing.assert_array_equal(type2_indicators(m, kins), one)
        np.testing.assert_array_equal([type2_sign(m, k) for k in kins], np.sign(one))


def test_sign_changes_find_two_roots_between_two_samples():
    """Roots against the analytic ones, where the grid shows no sign change."""
    from crossing.singularity import find_sign_changes

    grid = np.linspace(0.0, 1.0, 101)  # cells of 0.01
    cases = [
        (lambda x: (x - 0.503) * (x - 0.507), [0.503, 0.507]),  # both in [0.50, 0.51]
        (lambda x: (x - 0.2) * (x - 0.503) * (x - 0.507), [0.2, 0.503, 0.507]),
        (lambda x: (x - 0.001) * (x - 0.004), [0.001, 0.004]),  # in the first cell
        (lambda x: (x - 0.9955) * (x - 0.9985), [0.9955, 0.9985]),  # in the last cell
        (lambda x: (x - 0.505) ** 2 + 1e-4, []),  # a dip that stays positive
        (lambda x: (x - 0.505) ** 2, []),  # a tangency: no sign change
        (lambda x: np.cos(40 * x), [(2 * k + 1) * np.pi / 80 for k in range(13)]),
    ]
    for f, expected in cases:
        roots = find_sign_changes(f, grid)
        assert len(roots) == len(expected), (roots, expected)
        assert np.allclose(roots, expected, atol=1e-10)


def test_scan_finds_a_chord_of_the_locus_inside_one_scan_cell(five_bar):
    """A line just below the top (0, sqrt(0.06)) of the five-bar's locus meets it twice,
    0.0022 apart in s: inside one cell of the default 201-point scan. Reference: a scan
    10x finer (roots in separate cells) and the geometry (B, C, D collinear)."""
    from crossing.errors import NotSingularError

    y = np.sqrt(0.06) - 1e-7
    a = 0.1
    path = LinePath(np.array([-a, y]), np.array([a / 0.4975 - a, y]))  # top at s = 0.4975
    coarse = scan_path(five_bar, path)
    assert coarse.crossings and np.all(np.diff(np.sign(coarse.type2)) == 0)  # no bracket
    fine = scan_path(five_bar, path, n=2001).crossings
    assert len(fine) == 2 and fine[1] - fine[0] < 0.005
    assert np.allclose(coarse.crossings, fine, atol=1e-8)
    for s in coarse.crossings:
        q1, _, q2, _ = solve_pose(five_bar, path(s)).q
        B = np.array([-0.2 + 0.25 * np.cos(q1), 0.25 * np.sin(q1)])
        D = np.array([0.2 + 0.25 * np.cos(q2), 0.25 * np.sin(q2)])
        C = path(s)
        assert abs((C - B)[0] * (D - C)[1] - (C - B)[1] * (D - C)[0]) < 1e-9
    try:
        analyse_crossing(five_bar, path, 1.0)
    except NotSingularError as e:
        assert "meets the Type 2 locus 2 times" in str(e)
    else:
        raise AssertionError("a path through the locus twice was taken for one crossing")
