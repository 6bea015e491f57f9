"""The tier rule for many cameras (docs/many-cameras.md): the placement MILP and the
coverage MILP against the brute-force twin (tests/support/twins/optimise.py), the errors that
propose a fix, the lab keys and the report's tier table."""

from __future__ import annotations

import numpy as np
import pytest
from support.twins.optimise import brute_force_tiers, twin_tier

from camplace.errors import InfeasibleError
from camplace.optimise import Candidates, Fixed, place
from camplace.optimise import separation as sep


def directions(azimuth_deg, elevation_deg) -> np.ndarray:
    az = np.radians(np.asarray(azimuth_deg, dtype=float))
    el = np.radians(np.asarray(elevation_deg, dtype=float))
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)


# heights of candidates 4 m from the target: below 0.7 m, between, above 2.0 m
TIERS = ((-4.0, 0.7), (0.7, 2.0))


def _instance(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(9, 15))
    az = rng.choice(np.arange(0, 360, 20.0), size=n) if seed % 2 else rng.uniform(0, 360, n)
    el = rng.choice([-5.0, 5.0, 12.0, 20.0, 35.0], size=n) if seed % 3 else rng.uniform(-10, 45, n)
    cost = rng.integers(0, 5, n).astype(float) if seed % 2 else rng.uniform(0, 10, n)
    cands = Candidates.from_directions(directions(az, el), cost)
    k_total = int(rng.integers(4, 6))
    return cands, k_total, rng


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(16))
@pytest.mark.parametrize("with_kept", [False, True])
def test_tiered_milp_matches_brute_force(seed, with_kept):
    cands, k_total, rng = _instance(seed)
    min_sep = (100.0, 120.0, 150.0, 100.0)[seed % 4]  # K * min > 360: the tier rule is on
    min_sight = (15.0, 10.0, 25.0, 0.0)[seed % 4]
    fixed, fixed_height = Fixed(), np.zeros(0)
    if with_kept:
        kaz, kel = [float(rng.uniform(0, 360))], [float(rng.choice([0.0, 30.0]))]
        s = directions(kaz, kel)
        fixed_height = 4.0 * s[:, 2]
        fixed = Fixed(names=("kept",), azimuth=kaz, sight=s, height=fixed_height)
    assert k_total * min_sep > 360
    sets, costs = brute_force_tiers(cands, k_total, fixed, fixed_height, TIERS, min_sep, min_sight)
    kw = dict(fixed=fixed, min_separation_deg=min_sep, height_tiers=TIERS, min_sight_deg=min_sight)
    if not sets:
        with pytest.raises(InfeasibleError):
            place(cands, k_total, **kw)
        return
    result = place(cands, k_total, **kw)
    assert result.status == "optimal"
    assert result.cost == pytest.approx(costs.min(), rel=1e-6, abs=1e-9)
    assert tuple(result.chosen) in sets
    assert result.tiers["tier"] == tuple(twin_tier(cands.height[list(result.chosen)], TIERS))


def test_the_paper_rule_holds_below_360_degrees():
    # 3 cameras x 100 degrees = 300 <= 360: every pair 100 degrees apart, tiers or not
    cands = Candidates.from_directions(directions([0, 10, 120, 130, 240, 250], [0, 30, 0, 30, 0, 30]), [1, 0, 1, 0, 1, 0])
    r = place(cands, 3, min_separation_deg=100, height_tiers=TIERS)
    assert r.tiers == {}
    assert r.cost == 0.0


def test_tiers_fit_twice_the_cameras_of_one_ring():
    # 8 columns 45 degrees apart, two heights: 16 cameras fit in two tiers, 8 in one ring
    az = np.tile(np.arange(0, 360, 45.0), 2)
    el = np.repeat([0.0, 30.0], 8)
    cands = Candidates.from_directions(directions(az, el), np.arange(16.0))
    with pytest.raises(InfeasibleError, match="at most 8 fit around the target"):
        place(cands, 16, min_separation_deg=45)
    r = place(cands, 16, min_separation_deg=45, height_tiers=TIERS)
    assert sorted(r.chosen) == list(range(16)) and r.tiers["min_sight_found"] == pytest.approx(30.0)
    # a line-of-sight minimum above the 30 degrees between the two rings: not 16
    with pytest.raises(InfeasibleError, match="min_sight_deg"):
        place(cands, 16, min_separation_deg=45, height_tiers=TIERS, min_sight_deg=31)


def test_tier_of_bands_and_the_ceiling():
    tiers = ((1.8, 2.4), (2.4, 3.0), "ceiling")
    h = np.array([1.7, 1.8, 2.39, 2.4, 3.0, 3.0, 2.0])
    ceil = np.array([False, False, False, False, False, True, True])
    got = sep.tier_of(h, ceil, tiers)
    assert got.tolist() == [-1, 0, 0, 1, 1, 2, 2]
    assert [(-1 if t is None else t) for t in twin_tier(h, list(tiers), ceil)] == got.tolist()
    assert sep.tier_of(h, ceil, ((1.8, 2.4),)).tolist() == [-1, 0, 0, 0, -1, -1, -1]


def test_widest_fit_is_the_largest_minimum_that_fits():
    az = np.arange(0, 360, 10.0)
    fits = lambda w: sep.max_fit_azimuth(az, w)  # noqa: E731
    assert sep.widest_fit(fits, 12, hi=30.0, resolution=0.1) == pytest.approx(30.0)
    assert sep.widest_fit(fits, 13, hi=360 / 13, resolution=0.1) == pytest.approx(20.0)  # 36 columns: steps of 10
    assert fits(20.0) >= 13 and fits(20.1) < 13


# ----------------------------------------------------------------------------- through the CLI

TIER_LAB = """
name: tier lab
room: {x: [-2.0, 4.0], y: [-2.0, 3.0], z: [0.0, 2.5]}
grid: {cell: 0.05}
volume: {x: [-0.5, 1.8], y: [0.0, 1.0], z: [0.0, 1.5]}
mounting:
  height: [1.0, 2.5]
  spacing: 0.25
"""


@pytest.fixture(scope="module")
def tier_map(tmp_path_factory):
    from test_cli import _walker

    from camplace.cli import main

    d = tmp_path_factory.mktemp("tiers")
    trial = _walker(d / "walk01.c3d")
    lab = d / "lab.yaml"
    lab.write_text(TIER_LAB)
    assert main(["-q", "map", "--lab", str(lab), str(trial), "--out", str(d / "maps")]) == 0
    return d, lab, d / "maps" / "occlusion.npz"


def _solve(lab, omap, out, *args):
    from camplace.cli import main

    return main(["-q", "solve", "--lab", str(lab), "--map", str(omap), "--out", str(out), *args])


def _one_error(capsys) -> str:
    err = capsys.readouterr().err.splitlines()
    errors = [line for line in err if line.startswith("camplace: error: ")]
    assert len(errors) == 1 and errors == err[-1:]
    return errors[0]


def test_an_impossible_request_proposes_what_fits(tier_map, capsys):
    import re

    d, lab, omap = tier_map
    assert _solve(lab, omap, d / "r1", "-k", "12") == 2
    line = _one_error(capsys)
    got = re.fullmatch(
        r"camplace: error: 12 cameras at 45° minimum azimuth separation cannot fit: at most 8 fit around the target "
        r"\(360°/45°\); 12 fit at ([0-9.]+)° or less, or at 45° in (\d) height tiers \(mounting.tiers: (.+)\)",
        line,
    )
    assert got, line
    widest, n_tiers, tiers = float(got[1]), int(got[2]), got[3]
    assert not (d / "r1").exists()
    # the proposals hold: 12 fit at the widest minimum, and at 45 degrees in the tiers proposed
    assert _solve(lab, omap, d / "r2", "-k", "12", "--min-separation", str(widest)) == 0
    assert _solve(lab, omap, d / "r3", "-k", "12", "--min-separation", str(widest + 0.5)) == 2
    capsys.readouterr()
    tiered = d / "tiered.yaml"
    tiered.write_text(TIER_LAB + f"  tiers: {tiers}\n")
    assert _solve(tiered, omap, d / "r4", "-k", "12") == 0
    out = capsys.readouterr().out
    assert out.count("  tier ") == n_tiers and "within a tier (minimum 45°)" in out
    html = (d / "r4" / "report.html").read_text()
    assert "Height tiers" in html and "angles to the next camera" in html


def test_too_many_for_the_tiers_says_how_many_fit(tier_map, capsys):
    d, lab, omap = tier_map
    tiered = d / "two.yaml"
    tiered.write_text(TIER_LAB + "  tiers: [[1.0, 1.75], [1.75, 2.5]]\n")
    assert _solve(tiered, omap, d / "r5", "-k", "20") == 2
    line = _one_error(capsys)
    import re

    got = re.fullmatch(
        r"camplace: error: 20 cameras at 45° minimum azimuth separation within a tier cannot fit in the lab's 2 tiers "
        r"\(mounting.tiers\): at most (\d+) fit \((\d) \+ (\d), tier by tier\); 20 fit at ([0-9.]+)° or less within a tier",
        line,
    )
    assert got, line
    assert int(got[1]) == int(got[2]) + int(got[3]) < 20 and int(got[2]) <= 8 and float(got[4]) < 45


# ----------------------------------------------------------------------------- the coverage solve


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(8))
def test_coverage_milp_with_tiers_matches_brute_force(seed):
    from support.twins.coverage import coverage_value

    from camplace.optimise import coverage as cv
    from camplace.optimise import search as sr

    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(8, 13))
    az = rng.choice(np.arange(0, 360, 20.0), n)
    el = rng.choice([-5.0, 12.0, 25.0, 40.0], n)
    cands = Candidates.from_directions(directions(az, el), rng.random(n))
    P = int(rng.integers(20, 50))
    seen = rng.random((P, n)) < rng.choice([0.9, 0.6, 0.3], P)[:, None]
    weight = rng.integers(1, 4, P).astype(float)
    k_total, min_sep, min_sight = 4, 100.0, (15.0, 25.0)[seed % 2]
    # the feasible sets by the twin's tier rule, then the best by the twin's coverage value
    sets, _ = brute_force_tiers(cands, k_total, Fixed(), np.zeros(0), TIERS, min_sep, min_sight)
    rows = sr.merge_rows(seen, weight, np.zeros(P, dtype=int), k_total, 2, 0.0)
    kw = dict(min_separation_deg=min_sep, height_tiers=TIERS, min_sight_deg=min_sight, restarts=3)
    if not sets:
        with pytest.raises(InfeasibleError):
            cv.place_coverage(cands, rows, k_total, **kw)
        return
    values = [coverage_value(seen, weight, np.zeros(P, dtype=int), s, 2) for s in sets]
    best = min(values)
    res = cv.place_coverage(cands, rows, k_total, **kw)
    assert tuple(sorted(res.chosen)) in set(sets)  # feasible under the twin's rule
    assert coverage_value(seen, weight, np.zeros(P, dtype=int), res.chosen, 2) == pytest.approx(best, abs=1e-6)
    assert res.status == "optimal"


def test_out_of_time_layouts_are_repaired_to_the_rule():
    from camplace.optimise.milp import MilpResult
    from camplace.optimise.placement import Stages

    az = np.tile(np.arange(0, 360, 45.0), 2)
    el = np.repeat([0.0, 30.0], 8)
    cands = Candidates.from_directions(directions(np.append(az, [5.0, 10.0]), np.append(el, [2.0, 1.0])), np.arange(18.0))
    ctx = Stages(cands, Fixed(), "azimuth", 45.0, None, solver="HIGHS", k_total=16, height_tiers=TIERS, min_sight=15.0)
    # a "relaxed" layout with 16 and 17 (5 and 10 degrees, near camera 0) in it
    last = MilpResult(np.arange(18)[[0, 1, 2, 3, 4, 5, 6, 16, 8, 9, 10, 11, 12, 13, 14, 17]], "optimal", 100.0, 0.0, 0.0, 1, 18)
    got, res = ctx._repair(np.arange(18), last.chosen, 16, 45.0, last)
    assert sorted(got) == list(range(16))  # 16 and 17 are too close to 0 and 8: replaced by 7 and 15
    assert res.status == "time_limit"
    sets, _ = brute_force_tiers(cands, 16, Fixed(), np.zeros(0), TIERS, 45.0, 15.0)
    assert tuple(got) in sets


def test_out_of_time_inside_a_lazy_round_repairs_the_last_layout():
    # The time runs out inside the second round's MILP (no solution): the first round's
    # layout (two lines of sight too close) is repaired to the rule, not thrown away.
    from camplace.optimise.milp import MilpResult
    from camplace.optimise.placement import Stages

    # a low ring (0-3) and a high ring (4-7) 90 degrees apart, and 8 in the high ring
    # 3 degrees round from 0 but only 12 degrees above it: its line of sight is too close
    az = [0.0, 90.0, 180.0, 270.0] * 2 + [3.0]
    el = [0.0] * 4 + [30.0] * 4 + [12.0]
    cands = Candidates.from_directions(directions(az, el), np.arange(9.0))
    ctx = Stages(cands, Fixed(), "azimuth", 60.0, None, solver="HIGHS", k_total=8, height_tiers=TIERS, min_sight=15.0)
    first = MilpResult(np.array([0, 1, 2, 3, 5, 6, 7, 8]), "optimal", 30.0, 0.0, 0.0, 1, 9)
    answers = [first, MilpResult(None, "time_limit", np.nan, np.nan, 0.0, 1, 9)]
    ctx._run = lambda *a, **kw: answers.pop(0)
    got, res = ctx._solve_tiered(np.arange(9), 8, 60.0, None, (), warm=False)
    assert not answers  # both rounds ran
    assert got is not None and res.status == "time_limit"
    assert list(got) == list(range(8))  # 8 (the dearer of the close pair) replaced by 4
    sets, _ = brute_force_tiers(cands, 8, Fixed(), np.zeros(0), TIERS, 60.0, 15.0)
    assert tuple(got) in sets
    assert res.objective == 30.0  # the first round's relaxation: the bound of the gap


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(4))
def test_robust_solve_with_tiers_matches_brute_force(seed):
    """The worst single camera failure (camplace.optimise.robust) under the tier rule:
    the best worst failure over the twin's feasible sets."""
    from support.twins.failure import worst_of

    from camplace.optimise import robust as rb

    rng = np.random.default_rng(300 + seed)
    n = int(rng.integers(8, 12))
    az = rng.choice(np.arange(0, 360, 20.0), n)
    el = rng.choice([-5.0, 12.0, 25.0, 40.0], n)
    cands = Candidates.from_directions(directions(az, el), rng.random(n))
    P = int(rng.integers(20, 40))
    seen = rng.random((P, n)) < rng.choice([0.9, 0.6, 0.3], P)[:, None]
    weight = rng.integers(1, 4, P).astype(float)
    k_total, min_sep, min_sight = 4, 100.0, (15.0, 25.0)[seed % 2]
    sets, _ = brute_force_tiers(cands, k_total, Fixed(), np.zeros(0), TIERS, min_sep, min_sight)
    kept = np.zeros((P, 0), dtype=bool)
    kw = dict(min_separation_deg=min_sep, height_tiers=TIERS, min_sight_deg=min_sight, restarts=3)
    if not sets:
        with pytest.raises(InfeasibleError):
            rb.place_robust(cands, seen, weight, k_total, **kw)
        return
    best = min(worst_of(seen, kept, weight, s, 2) for s in sets)
    res = rb.place_robust(cands, seen, weight, k_total, **kw)
    assert tuple(sorted(res.chosen)) in set(sets)  # feasible under the twin's rule
    assert worst_of(seen, kept, weight, res.chosen, 2) == pytest.approx(best)
    assert res.status == "optimal"


# ----------------------------------------------------------------------------- evaluate


def test_evaluate_checks_a_tiered_layout_by_the_tier_rule(tier_map, capsys):
    """The solved 12-camera layout breaks nothing under the tier rule it was solved by;
    the same layout in the lab without tiers breaks the all-pairs rule."""
    from camplace.cli import main

    d, lab, omap = tier_map
    tiered = d / "eval-tiered.yaml"
    tiered.write_text(TIER_LAB + "  tiers: [[1.0, 1.75], [1.75, 2.5]]\n")
    assert _solve(tiered, omap, d / "e1", "-k", "12", "--min-separation", "40") == 0
    layout = d / "e1" / "layout.yaml"
    capsys.readouterr()
    args = ["-q", "evaluate", str(layout), "--map", str(omap), "--min-separation", "40"]
    assert main([*args, "--lab", str(tiered), "--out", str(d / "e2")]) == 0
    out = capsys.readouterr().out
    assert "too close" not in out
    assert main([*args, "--lab", str(lab), "--out", str(d / "e3")]) == 0
    out = capsys.readouterr().out
    assert "too close" in out and "within a tier" not in out


def test_violations_under_the_tier_rule_name_the_rule_they_break():
    from camplace.io.lab import parse_lab
    from camplace.model import Camera
    from camplace.optimise.evaluate import violations

    lab = parse_lab(TIER_LAB + "  tiers: [[1.0, 1.75], [1.75, 2.5]]\n", "tiers.yaml")
    target = np.array([0.6, 0.5, 1.0])

    def cam(name, az_deg, z, r=3.0):
        a = np.radians(az_deg)
        return Camera(name=name, position=target + np.array([r * np.cos(a), r * np.sin(a), z - target[2]]))

    # ten cameras 40 degrees apart in azimuth around the target, five low and five high
    cams = [cam(f"c{i}", 36.0 * i, 1.2 if i % 2 else 2.2) for i in range(10)]
    assert violations(cams, target, "z", "azimuth", 45.0, lab) == []  # 72 degrees within each tier
    # all pairs: every neighbour is 36 degrees away
    assert len(violations(cams, target, "z", "azimuth", 45.0)) == 10
    # a low camera moved next to another low one: within a tier, 8 degrees
    cams[3] = cam("c3", 36.0 * 1 + 8.0, 1.2)
    got = violations(cams, target, "z", "azimuth", 45.0, lab)
    within = [v for v in got if v.rule == "within a tier"]
    assert [set(v.cameras) for v in within] == [{"c1", "c3"}] and within[0].deg == pytest.approx(8.0)
    # a high camera straight above a low one keeps its tier distance but not its line of sight
    cams[4] = cam("c4", 36.0 * 1, 1.8)  # about 11 degrees above c1's line of sight
    got = violations(cams, target, "z", "azimuth", 45.0, lab)
    assert any(v.rule == "lines of sight" and set(v.cameras) == {"c1", "c4"} for v in got)


# ----------------------------------------------------------------------------- running sums


@pytest.mark.parametrize("seed", range(6))
def test_window_runs_are_the_windows_over_running_sums(seed):
    rng = np.random.default_rng(seed)
    az = np.unique(rng.uniform(0, 360, int(rng.integers(3, 60))))
    for width in (10.0, 45.0, 170.0, 400.0):
        w = sep.azimuth_windows(az, width)
        runs = sep.window_runs(w)
        assert np.all(np.diff(runs.indptr) <= 4)  # a run, or two when it wraps round
        z = rng.random((len(az), 5))
        assert np.allclose(w @ z, runs @ np.cumsum(z, axis=0))
        assert np.allclose(sep.running_sums(len(az)) @ np.cumsum(z, axis=0), z)


@pytest.fixture
def running_sums_always(monkeypatch):
    # the running-sum form of the windows on every model, however small
    monkeypatch.setattr(sep, "use_runs", lambda windows, runs=None: windows is not None and windows.nnz > 0)


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(16))
def test_tiered_milp_over_running_sums_matches_brute_force(seed, running_sums_always):
    cands, k_total, rng = _instance(seed)
    min_sep = (100.0, 120.0, 150.0, 100.0)[seed % 4]
    min_sight = (15.0, 10.0, 25.0, 0.0)[seed % 4]
    sets, costs = brute_force_tiers(cands, k_total, Fixed(), np.zeros(0), TIERS, min_sep, min_sight)
    kw = dict(min_separation_deg=min_sep, height_tiers=TIERS, min_sight_deg=min_sight)
    if not sets:
        with pytest.raises(InfeasibleError):
            place(cands, k_total, **kw)
        return
    result = place(cands, k_total, **kw)
    assert result.status == "optimal"
    assert result.cost == pytest.approx(costs.min(), rel=1e-6, abs=1e-9)
    assert tuple(result.chosen) in sets


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(4))
def test_coverage_milp_over_running_sums_matches_brute_force(seed, running_sums_always):
    test_coverage_milp_with_tiers_matches_brute_force(seed)
