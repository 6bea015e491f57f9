"""The failure of one camera (camplace.optimise.failure): the figures against a twin that
removes each camera and counts again, the robust solve against a brute-force twin, and
both through compare, solve and the command line."""

from __future__ import annotations

import numpy as np
import pytest
from support.twins.failure import brute_force, one_failure, worst_of
from test_coverage import LAB_YAML, _directions, _walker

import camplace
from camplace.cli import main
from camplace.commands import SolveOptions
from camplace.errors import ConfigError
from camplace.optimise import failure as fl
from camplace.optimise import robust as rb
from camplace.optimise import search as sr
from camplace.optimise.candidates import Candidates
from camplace.optimise.problem import Fixed

# ----------------------------------------------------------------------------- figures


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(10))
def test_figures_agree_with_removing_each_camera_and_counting(seed):
    rng = np.random.default_rng(seed)
    k, f, m = int(rng.integers(1, 7)), int(rng.integers(1, 9)), int(rng.integers(1, 6))
    seen = rng.random((k, f, m)) < rng.choice([0.3, 0.6, 0.9])
    valid = rng.random((f, m)) < 0.85
    seen &= valid  # a camera sees nothing that is not in the data
    for n_min in (1, 2, 3):
        got = fl.failure_figures(seen, valid, n_min)
        none, each = one_failure(seen, valid, n_min)
        assert got.below == none and got.marker_frames == int(valid.sum())
        assert [c.below for c in got.cameras] == each
        assert [c.loss for c in got.cameras] == [e - none for e in each]
        assert got.worst_below == max(each) and got.worst_loss == max(each) - none
        if max(each) == none:  # no failure loses anything: no worst camera
            assert got.worst is None
        else:
            assert got.cameras[[c.name for c in got.cameras].index(got.worst)].below == max(each)
    w = rng.integers(1, 4, (f, m)).astype(float)
    got = fl.failure_figures(seen, valid, 2, weight=w)
    none, each = one_failure(seen, valid, 2, weight=w)
    assert got.below == pytest.approx(none) and [c.below for c in got.cameras] == pytest.approx(each)


def test_figures_of_no_camera_and_bad_values():
    got = fl.failure_figures(np.zeros((0, 4, 2), dtype=bool), np.ones((4, 2), dtype=bool))
    assert got.worst is None and got.below == 8 and got.worst_below == 8 and got.cameras == ()
    with pytest.raises(ConfigError, match="min_cameras: 0 is not allowed"):
        fl.failure_figures(np.ones((2, 3), dtype=bool), min_cameras=0)
    with pytest.raises(ValueError, match="valid must have the shape"):
        fl.failure_figures(np.ones((2, 3), dtype=bool), np.ones(4, dtype=bool))


# ----------------------------------------------------------------------------- the robust solve


def _instance(seed, measure="azimuth", with_kept=False):
    rng = np.random.default_rng(500 + seed)
    n = int(rng.integers(7, 12))
    az = rng.choice(np.arange(0, 360, 15.0), n)
    el = rng.choice([10.0, 25.0, 40.0], n)
    sight = _directions(az, el)
    P = int(rng.integers(15, 35))
    p_see = rng.choice([0.9, 0.6, 0.3], P, p=[0.5, 0.35, 0.15])
    seen = rng.random((P, n)) < p_see[:, None]
    weight = rng.integers(1, 4, P).astype(float)
    fixed, kept_seen, kept_sight = Fixed(), np.zeros((P, 0), dtype=bool), None
    if with_kept:
        ka = float(rng.choice(np.arange(0, 360, 15.0)))
        kept_sight = _directions([ka], [20.0])
        fixed = Fixed(names=("kept",), azimuth=[ka], sight=kept_sight, cost=[0.0])
        kept_seen = (rng.random(P) < 0.7)[:, None]
    cands = Candidates.from_directions(sight, rng.random(n))
    return cands, seen, weight, fixed, kept_seen, kept_sight, sight


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(2))
@pytest.mark.parametrize("case", ["plain", "kept", "3d", "k4", "n3"])
def test_robust_solve_proves_the_optimum_the_twin_finds(seed, case):
    measure = "3d" if case == "3d" else "azimuth"
    cands, seen, weight, fixed, kept_seen, kept_sight, sight = _instance(seed, measure, with_kept=case == "kept")
    k_total = 4 if case in ("k4", "kept", "n3") else 3
    n_min = 3 if case == "n3" else 2
    k_new = k_total - len(fixed)
    min_sep = 40.0 if case != "k4" else 30.0
    worst, second, sets = brute_force(
        sight, seen, weight, k_new, min_sep, kept_sight=kept_sight, kept_seen=kept_seen, measure=measure, min_cameras=n_min
    )
    if not np.isfinite(worst):
        with pytest.raises(camplace.InfeasibleError):
            rb.place_robust(
                cands,
                seen,
                weight,
                k_total,
                kept_seen=kept_seen,
                fixed=fixed,
                measure=measure,
                min_separation_deg=min_sep,
                min_cameras=n_min,
            )
        return
    res = rb.place_robust(
        cands,
        seen,
        weight,
        k_total,
        kept_seen=kept_seen,
        fixed=fixed,
        measure=measure,
        min_separation_deg=min_sep,
        min_cameras=n_min,
        restarts=3,
    )
    assert worst_of(seen, kept_seen, weight, res.chosen, n_min) == pytest.approx(worst)
    assert res.worst == pytest.approx(worst) and res.status == "optimal"
    assert res.worst_bound <= worst + 1e-6 and res.worst_gap == pytest.approx(0.0, abs=1e-6)
    # ties in the worst failure go to the better ordinary coverage (a local search: the
    # best of the tied layouts on these small cases)
    assert res.uncovered == pytest.approx(second)
    assert tuple(sorted(res.chosen)) in {tuple(sorted(s)) for s in sets}
    assert res.min_separation_found >= min_sep - 1e-7


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(2))
def test_the_programme_alone_proves_the_optimum_from_a_poor_start(seed, monkeypatch):
    # one restart, stopped at once: the cutting planes must do the work
    cands, seen, weight, fixed, kept_seen, kept_sight, sight = _instance(seed)
    worst, _, _ = brute_force(sight, seen, weight, 3, 40.0)
    if not np.isfinite(worst):
        pytest.skip("no layout fits this instance")
    monkeypatch.setattr(
        rb,
        "_robust_search",
        lambda frows, keys, geo, allowed, start, deadline=None: (
            np.array(start),
            np.concatenate([[rb.worst_failure(frows, start)[0]], sr.score(keys, np.array(start), geo)]),
        ),
    )
    res = rb.place_robust(cands, seen, weight, 3, min_separation_deg=40.0, restarts=1)
    assert res.worst == pytest.approx(worst) and res.status == "optimal" and res.worst_bound <= worst + 1e-6


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(4))
def test_the_averaging_bound_is_a_lower_bound_and_the_mean_over_the_cameras(seed):
    cands, seen, weight, fixed, kept_seen, kept_sight, sight = _instance(seed, with_kept=seed % 2 == 1)
    k_total = 4
    worst, _, _ = brute_force(sight, seen, weight, k_total - len(fixed), 30.0, kept_sight=kept_sight, kept_seen=kept_seen)
    if not np.isfinite(worst):
        pytest.skip("no layout fits this instance")
    got = rb._averaging_bound(cands, seen, kept_seen, weight, k_total, fixed, 2, "azimuth", 30.0, None)
    assert np.isfinite(got) and got <= worst + 1e-6
    # its objective is the mean of the one-failure counts over the K cameras, layout by layout
    rng = np.random.default_rng(seed)
    for _ in range(5):
        chosen = rng.choice(len(sight), k_total - len(fixed), replace=False)
        cols = np.concatenate([seen[:, chosen], kept_seen], axis=1)
        _, each = one_failure(cols.T, np.ones(len(weight), dtype=bool), 2, weight=weight)
        rows = sr.merge_rows(seen, weight * 0.5, kept_seen.sum(axis=1), k_total - len(fixed), 2, margin=1.0)
        assert sr.tier1(rows, chosen) == pytest.approx(np.mean(each))


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(5))
def test_merged_failure_rows_score_every_layout_as_the_twin_does(seed):
    rng = np.random.default_rng(900 + seed)
    P, n, k = 60, 9, 3
    seen = rng.random((P, n)) < rng.choice([0.95, 0.6, 0.2], P)[:, None]
    seen[:10] = seen[10:20]
    kept = rng.random((P, 2)) < 0.5
    weight = rng.integers(1, 3, P).astype(float)
    for n_min in (2, 3):
        frows = rb.failure_rows(seen, kept, weight, k, n_min)
        assert len(frows.weight) < P
        for _ in range(15):
            chosen = rng.choice(n, k, replace=False)
            assert rb.worst_failure(frows, chosen)[0] == pytest.approx(worst_of(seen, kept, weight, chosen, n_min))


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(4))
def test_local_search_alone_never_beats_the_optimum(seed):
    cands, seen, weight, fixed, kept_seen, kept_sight, sight = _instance(seed)
    worst, _, _ = brute_force(sight, seen, weight, 3, 40.0)
    if not np.isfinite(worst):
        pytest.skip("no layout fits this instance")
    res = rb.place_robust(cands, seen, weight, 3, min_separation_deg=40.0, milp=False, restarts=4)
    assert res.worst >= worst - 1e-9 and res.status in ("local search", "optimal")
    assert res.worst == pytest.approx(worst_of(seen, kept_seen, weight, res.chosen, 2))


# ----------------------------------------------------------------------------- commands


def test_compare_reports_the_failure_of_one_camera(tmp_path, capsys):
    lab_path = tmp_path / "lab.yaml"
    lab_path.write_text(LAB_YAML)
    walk1 = _walker(tmp_path / "walk01.c3d")
    walk2 = _walker(tmp_path / "walk02.c3d", n_frames=9)
    r = camplace.run_compare([lab_path], [str(walk1), str(walk2)], lab=str(lab_path), out=tmp_path / "cmp")
    vis = r.comparison.visibility[0]
    none, each = one_failure(vis.seen, vis.valid, 2)
    f = r.summary["failures"][0]
    assert f["below"] == none and [c["below"] for c in f["cameras"]] == each
    assert [c["name"] for c in f["cameras"]] == ["wall1", "wall2", "wall3"]
    head = r.summary["table"][0]
    assert head["failure_worst_below"] == max(each) and head["failure_below"] == head["marker_frames_below_2"]
    rows = [x for x in r.summary["by_trial"] if x["layout"] == "lab"]
    for x in rows:
        part = vis.segment == vis.trials.index(x["trial"])
        n0, e = one_failure(vis.seen[:, part], vis.valid[part], 2)
        assert x["failure_worst_loss"] == max(e) - n0
    html = (tmp_path / "cmp" / "report.html").read_text()
    assert "The failure of one camera" in html and "worst single failure" in html
    capsys.readouterr()
    assert main(["compare", str(lab_path), str(walk1), "--lab", str(lab_path), "--out", str(tmp_path / "cmp2")]) == 0
    assert "one camera failing: " in capsys.readouterr().out


def test_robust_solve_through_the_commands_and_the_command_line(tmp_path, capsys):
    lab_path = tmp_path / "lab.yaml"
    lab_path.write_text(LAB_YAML)
    trial = _walker(tmp_path / "walk01.c3d")
    out = tmp_path / "res"
    r = camplace.run_solve([str(trial)], lab=str(lab_path), request=SolveOptions(cameras=3, alternatives=0, robust=True), out=out)
    s = r.layout.info
    assert s.robust and s.objective_kind == "coverage" and s.status == "optimal"
    f = s.robust.failure
    lab = camplace.load_lab(lab_path)
    again = fl.layout_failures(r.layout, [camplace.load_trial(trial, lab)], lab)
    assert f == again and s.robust.worst_failure == pytest.approx(f.worst_below)
    assert "robust" in (out / "report.html").read_text()
    capsys.readouterr()
    assert (
        main(["solve", "-k", "3", "--lab", str(lab_path), str(trial), "--robust", "--alternatives", "0", "--out", str(tmp_path / "cli")])
        == 0
    )
    assert "robust: worst single camera failure" in capsys.readouterr().out


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--objective", "summed-occlusion", "--robust"], "--robust: needs the coverage objective, not summed-occlusion"),
        (["--robust", "--solver", "SCIP"], "--solver: 'SCIP' is not available with --robust; expected HIGHS"),
        (["--robust", "--min-cameras", "0"], "--min-cameras: 0 is not allowed"),
    ],
)
def test_command_line_refuses_bad_robust_requests_in_one_line(tmp_path, capsys, extra, message):
    lab_path = tmp_path / "lab.yaml"
    lab_path.write_text(LAB_YAML)
    trial = _walker(tmp_path / "walk01.c3d")
    assert (
        main(["solve", "-k", "3", "--lab", str(lab_path), str(trial), "--alternatives", "0", *extra, "--out", str(tmp_path / "bad")]) == 2
    )
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("camplace: error:")]
    assert len(errors) == 1 and message in errors[0] and "Traceback" not in err
    assert not (tmp_path / "bad").exists()


def test_solve_options_refuse_a_robust_that_is_not_a_flag():
    with pytest.raises(ConfigError, match=r"--robust: 'yes' is not allowed; expected True or False"):
        SolveOptions(cameras=3, robust="yes")


def test_evaluate_gives_the_failure_of_one_camera(tmp_path, capsys):
    lab_path = tmp_path / "lab.yaml"
    lab_path.write_text(LAB_YAML)
    trial = _walker(tmp_path / "walk01.c3d")
    r = camplace.run_evaluate(lab_path, [str(trial)], lab=str(lab_path))
    lab = camplace.load_lab(lab_path)
    vis = camplace.predict_visibility(r.layout, [camplace.load_trial(trial, lab)], lab=lab)
    none, each = one_failure(vis.seen, vis.valid, 2)
    f = r.layout.info.failure
    assert f.below == none and [c.below for c in f.cameras] == each
    from camplace.commands.evaluate import evaluate_summary

    assert evaluate_summary(r)["failure"] == f.to_dict()
    capsys.readouterr()
    assert main(["evaluate", str(lab_path), str(trial), "--lab", str(lab_path), "--out", str(tmp_path / "ev")]) == 0
    assert "one camera failing: " in capsys.readouterr().out


@pytest.mark.filterwarnings("ignore:the occlusion map is zero at every candidate")
def test_python_solve_takes_robust_with_the_coverage_objective_only(tmp_path):
    lab_path = tmp_path / "lab.yaml"
    lab_path.write_text(LAB_YAML.replace(", objective: coverage", ""))
    lab = camplace.load_lab(lab_path)
    trial = camplace.load_trial(_walker(tmp_path / "walk01.c3d"), lab)
    got = camplace.solve([trial], lab, 3, objective="coverage", robust=True)
    assert got.info.robust and got.info.robust.failure.worst_below >= got.info.full.below
    with pytest.raises(ConfigError, match="robust: needs the coverage objective"):
        camplace.solve([trial], lab, 3, robust=True, alternatives=0)
    assert "objective_kind" not in camplace.solve([trial], lab, 3, robust=False, alternatives=0).info.to_dict()
