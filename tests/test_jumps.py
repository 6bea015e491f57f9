"""Drop-out in millimetres (camplace.visibility.jumps): the ray-error model, the
covariance of the least-squares point and the predicted jump at each change of a
marker's camera set, against a slow loop over the samples and against a simulation
twin (support.twins.jumps) that reconstructs noisy rays and never uses the formula."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from support.twins.jumps import reconstruct, simulated_jumps

import camplace
from camplace.body import segments_for
from camplace.errors import ConfigError
from camplace.io.lab import dump_lab, parse_lab
from camplace.model import Camera, Layout
from camplace.visibility import MISSING, Visibility, visibility
from camplace.visibility import jumps as jp

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _random_cameras(rng, c: int) -> np.ndarray:
    """``c`` camera centres on the walls of a 10 m x 8 m x 3 m room around the origin."""
    ang = rng.uniform(0, 2 * math.pi, c)
    r = rng.uniform(3.0, 6.0, c)
    return np.stack([r * np.cos(ang), r * np.sin(ang), rng.uniform(1.5, 3.0, c)], axis=1)


def _random_visibility(rng, c: int, f: int, m: int, p_seen: float = 0.7, p_flip: float = 0.15) -> Visibility:
    """Seen sets that persist and flip now and then, a few gaps, two trials."""
    seen = np.empty((c, f, m), dtype=bool)
    seen[:, 0] = rng.random((c, m)) < p_seen
    for t in range(1, f):
        flip = rng.random((c, m)) < p_flip
        seen[:, t] = seen[:, t - 1] ^ flip
    state = np.where(seen, 0, 1).astype(np.uint8)
    state[:, rng.random((f, m)) < 0.05] = MISSING
    segment = (np.arange(f) >= f // 2).astype(np.int64)
    frames = np.where(segment == 0, np.arange(f), np.arange(f) - f // 2)
    return Visibility(
        "random", tuple(f"c{i}" for i in range(c)), tuple(f"m{i}" for i in range(m)), state, frames, segment, ("a", "b"), (100.0, 100.0)
    )


# ----------------------------------------------------------------------------- ray errors


def test_ray_error_from_the_lab_keys_and_from_a_vicon_calibration():
    lab = parse_lab("room: {x: [0, 10], y: [0, 8], z: [0, 3]}\ncamera: {fov: [60, 40], ray_error_px: 0.5, resolution_px: 1000}\n", "l.yaml")
    lay = Layout((Camera("a", [1, 1, 2]), Camera("b", [9, 1, 2], fov_deg=(90, 60)), Camera("c", [9, 7, 2], ray_error_deg=0.02)))
    got = jp.ray_error_rad(lay, lab) * math.sqrt(2)  # per axis -> the RMS 2-D error
    assert got[0] == pytest.approx(math.atan(0.5 * 2 * math.tan(math.radians(30)) / 1000))
    assert got[1] == pytest.approx(math.atan(0.5 * 2 * math.tan(math.radians(45)) / 1000))
    assert got[2] == pytest.approx(math.radians(0.02))
    # without a lab: the schema's defaults and the default lens
    alone = jp.ray_error_rad(Layout((Camera("a", [0, 0, 0]),)))[0] * math.sqrt(2)
    assert alone == pytest.approx(math.atan(0.2 * 2 * math.tan(math.radians(22.4)) / 2352))


def test_each_vendor_file_gives_what_it_has():
    lab = camplace.load_lab(EXAMPLES / "calibration" / "lab.yaml")
    vicon = camplace.read_layout(EXAMPLES / "calibration" / "gait-lab.xcp", lab)
    cal = vicon.calibration
    for cam, cc in zip(vicon.layout.cameras, cal.cameras):  # IMAGE_ERROR [px] over the focal length [px]
        assert cam.ray_error_deg == pytest.approx(math.degrees(math.atan(cc.residual_px / np.mean(cc.focal_px))))
    for name in ("gait-lab.qca.txt", "gait-lab.mcal"):  # no image residual: the lab's
        other = camplace.read_layout(EXAMPLES / "calibration" / name, lab).layout
        assert all(math.isnan(c.ray_error_deg) for c in other.cameras)


def test_a_cameras_ray_error_is_written_and_read_back(tmp_path):
    lay = Layout((Camera("a", [1, 1, 2], ray_error_deg=0.0031), Camera("b", [2, 1, 2])), name="l")
    camplace.save_layout(lay, tmp_path / "l.yaml")
    back = camplace.load_layout(tmp_path / "l.yaml")
    assert back.cameras[0].ray_error_deg == 0.0031 and math.isnan(back.cameras[1].ray_error_deg)
    lab = parse_lab("room: {x: [0, 10], y: [0, 8], z: [0, 3]}\ncamera: {ray_error_px: 0.3}\n", "l.yaml")
    assert parse_lab(dump_lab(lab), "d.yaml").camera.ray_error_px == 0.3


@pytest.mark.parametrize(
    "text, match",
    [
        ("camera: {ray_error_px: 0}", "camera.ray_error_px: 0 is not positive"),
        ("camera: {resolution_px: -5}", "camera.resolution_px: -5 is not positive"),
        ("cameras: [{name: a, position: [1, 1, 1], ray_error_deg: -1}]", r"cameras\[0\].ray_error_deg: -1 is outside"),
    ],
)
def test_bad_ray_errors_are_refused_in_one_line(text, match):
    with pytest.raises(ConfigError, match=match):
        parse_lab("room: {x: [0, 10], y: [0, 8], z: [0, 3]}\n" + text + "\n", "l.yaml")


def test_jump_threshold_is_checked():
    for bad in (0, -1, float("nan"), float("inf"), True, "1"):
        with pytest.raises(ConfigError, match="--jump-mm"):
            jp.check_jump_mm(bad)
    assert jp.check_jump_mm(2) == 2.0


# ----------------------------------------------------------------------------- the formula


def test_covariance_of_three_orthogonal_rays():
    # each axis is seen across by two of the three rays, each with an error of 1 mm there
    c = jp.point_covariance([[2, 0, 0], [0, 2, 0], [0, 0, 2]], [0, 0, 0], [5e-4] * 3)
    assert np.allclose(c, np.eye(3) * (1e-3) ** 2 / 2)


def test_the_least_squares_point_has_the_predicted_covariance_and_nested_differences_are_independent():
    # simulated with the twin's reconstruction: Sigma_S, and cov(y_A, y_A - y_B) = 0 for B inside A
    rng = np.random.default_rng(7)
    cams = _random_cameras(rng, 5)
    sigma = rng.uniform(2e-4, 8e-4, 5)
    x = np.array([0.3, -0.2, 1.0])
    n = 40000
    omega = rng.normal(size=(n, 5, 3)) * sigma[None, :, None]
    xs = np.broadcast_to(x, (n, 3))
    a = np.ones((n, 5), dtype=bool)
    b = a.copy()
    b[:, 2] = False
    ya = reconstruct(cams, xs, omega, sigma, a) - x
    yb = reconstruct(cams, xs, omega, sigma, b) - x
    sa, sb = jp.point_covariance(cams, x, sigma), jp.point_covariance(cams[[0, 1, 3, 4]], x, sigma[[0, 1, 3, 4]])
    scale = np.sqrt(np.outer(np.diag(sa), np.diag(sa)))
    assert np.abs(np.cov(ya.T) - sa).max() < 0.05 * scale.max()
    cross = (ya - ya.mean(0)).T @ ((ya - yb) - (ya - yb).mean(0)) / n
    assert np.abs(cross).max() < 0.03 * np.sqrt(np.trace(sa) * np.trace(sb - sa))
    got = np.mean(np.sum((ya - yb) ** 2, axis=1))
    assert got == pytest.approx(np.trace(sb - sa), rel=0.03)


def _slow_jumps(vis, points, cams, sigma):
    """The predicted RMS jump [mm] at every change, one sample at a time (general
    formula, the covariances from point_covariance)."""
    out = {}
    for t in range(1, vis.n_frames):
        if vis.segment[t] != vis.segment[t - 1]:
            continue
        for m in range(vis.n_markers):
            if not (vis.valid[t, m] and vis.valid[t - 1, m]):
                continue
            a, b = vis.seen[:, t, m], vis.seen[:, t - 1, m]
            if (a == b).all():
                continue
            if a.sum() < 2 or b.sum() < 2:
                out[(t, m)] = math.nan
                continue
            x = points[(t, m)]
            sa = jp.point_covariance(cams[a], x, sigma[a])
            sb = jp.point_covariance(cams[b], x, sigma[b])
            both = a & b
            if both.sum():
                v = x - cams[both]
                d = np.linalg.norm(v, axis=1)
                u = v / d[:, None]
                mab = sum((np.eye(3) - np.outer(ui, ui)) / (s * di) ** 2 for ui, s, di in zip(u, sigma[both], d))
            else:
                mab = np.zeros((3, 3))
            e2 = np.trace(sa) + np.trace(sb) - 2 * np.trace(sa @ mab @ sb)
            out[(t, m)] = 1000 * math.sqrt(max(e2, 0.0))
    return out


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(6))
def test_predicted_jumps_agree_with_a_slow_loop(seed):
    rng = np.random.default_rng(seed)
    c, f, m = int(rng.integers(2, 9)), int(rng.integers(2, 40)), int(rng.integers(1, 6))
    vis = _random_visibility(rng, c, f, m)
    cams = _random_cameras(rng, c)
    sigma = rng.uniform(1e-4, 1e-3, c)
    frame, marker = jp.changes(vis)
    points = rng.uniform(-1, 1, (len(frame), 3)) + [0, 0, 1]
    got = jp.predicted_jumps(vis, points, cams, sigma)
    want = _slow_jumps(vis, {(int(t), int(k)): p for t, k, p in zip(frame, marker, points)}, cams, sigma)
    assert sorted(want) == sorted(zip(got.frame.tolist(), got.marker.tolist()))
    for t, k, r in zip(got.frame, got.marker, got.rms_mm):
        w = want[(int(t), int(k))]
        assert (math.isnan(w) and math.isnan(r)) or r == pytest.approx(w, rel=1e-7, abs=1e-9)
    # nested changes: the jump is the difference of the traces
    for t, k, r in zip(got.frame, got.marker, got.rms_mm):
        a, b = vis.seen[:, t, k], vis.seen[:, t - 1, k]
        if np.isfinite(r) and ((a <= b).all() or (b <= a).all()):
            x = points[(got.frame == t) & (got.marker == k)][0]
            tr = abs(np.trace(jp.point_covariance(cams[a], x, sigma[a])) - np.trace(jp.point_covariance(cams[b], x, sigma[b])))
            assert r == pytest.approx(1000 * math.sqrt(tr), rel=1e-6)


def test_parallel_rays_and_single_cameras_give_no_jump():
    cams = np.array([[-3.0, 0, 1], [-6.0, 0, 1], [0, 4.0, 1]])
    state = np.zeros((3, 3, 1), dtype=np.uint8)
    state[2, 1] = 1  # frame 1: only the two cameras on one line through the marker
    state[1:, 2] = 1  # frame 2: one camera
    vis = Visibility("p", ("a", "b", "c"), ("m",), state, [0, 1, 2], [0, 0, 0], ("t",), (100.0,))
    got = jp.predicted_jumps(vis, np.array([[0, 0, 1.0], [0, 0, 1.0]]), cams, np.full(3, 5e-4))
    assert got.frame.tolist() == [1, 2] and np.isnan(got.rms_mm).all()
    fig = got.figures()
    assert (fig.transitions, fig.unreconstructed, fig.median_mm, fig.rms_mm) == (0, 2, None, None)


def test_figures_count_what_the_samples_say():
    rng = np.random.default_rng(3)
    vis = _random_visibility(rng, 6, 60, 4)
    cams = _random_cameras(rng, 6)
    frame, _ = jp.changes(vis)
    j = jp.predicted_jumps(vis, rng.uniform(-1, 1, (len(frame), 3)), cams, np.full(6, 2e-3))
    fig = j.figures(0.7)
    r = j.rms_mm[j.defined]
    assert dict(fig.above) == {mm: int((r > mm).sum()) for mm in (0.5, 1.0, 2.0, 0.7)}
    assert fig.above_threshold == int((r > 0.7).sum())
    assert sum(m.transitions for m in fig.markers) == fig.transitions == len(r)
    assert sum(m.unreconstructed for m in fig.markers) == fig.unreconstructed == int((~j.defined).sum())
    assert sum(m.above for m in fig.markers) == fig.above_threshold
    k = int(np.argmax([m.transitions for m in fig.markers]))
    mine = j.rms_mm[j.defined & (j.marker == k)]
    assert fig.markers[k].median_mm == pytest.approx(np.median(mine), abs=1e-3)
    assert fig.markers[k].max_mm == pytest.approx(mine.max(), abs=1e-3)
    assert fig.rms_mm == pytest.approx(math.sqrt(np.mean(r**2)), abs=1e-3)
    assert set(fig.to_dict()) >= {"threshold_mm", "above_mm", "markers"} and "markers" not in fig.to_dict(markers=False)
    # the changes are exactly the frames where some camera's seen flag flips
    flips = (vis.seen[:, 1:] != vis.seen[:, :-1]).any(0)
    assert len(frame) == int((flips & vis._continues()[1:, None] & vis.valid[1:] & vis.valid[:-1]).sum())


# ----------------------------------------------------------------------------- the simulation twin


def _check_against_simulation(vis, points_before, points_after, frame, marker, cams, sigma, *, draws, seed, max_samples=400):
    """The formula's mean squared jump against the simulated one, held errors and errors
    per frame; returns the figures for the record."""
    rng = np.random.default_rng(seed)
    pred = jp.predicted_jumps(vis, points_after, cams, sigma, frame, marker)
    ok = np.flatnonzero(pred.defined)
    if len(ok) > max_samples:
        ok = np.sort(rng.choice(ok, max_samples, replace=False))
    assert len(ok) >= 20, "too few changes to test"
    ua = vis.seen[:, frame[ok], marker[ok]].T
    ub = vis.seen[:, frame[ok] - 1, marker[ok]].T
    want = np.mean((pred.rms_mm[ok] / 1000.0) ** 2)
    out = {}
    for held in (True, False):
        sq = simulated_jumps(cams, sigma, points_before[ok], points_after[ok], ub, ua, held=held, draws=draws, rng=rng)
        per_draw = sq.mean(axis=1)  # draws are independent trials; changes within one are not
        got, se = per_draw.mean(), per_draw.std(ddof=1) / math.sqrt(draws)
        out["held" if held else "per frame"] = (math.sqrt(want) * 1000, math.sqrt(got) * 1000, se / want)
        assert abs(got - want) < 4 * se + 0.01 * want, (held, got, want, se)
        # nested and swapped changes separately: the general formula, not only the traces
        nested = (ua <= ub).all(1) | (ub <= ua).all(1)
        for part in (nested, ~nested):
            if part.sum() >= 10:
                pd = sq[:, part].mean(axis=1)
                w = np.mean((pred.rms_mm[ok][part] / 1000.0) ** 2)
                assert abs(pd.mean() - w) < 4 * pd.std(ddof=1) / math.sqrt(draws) + 0.01 * w
    return out


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(4))
def test_the_formula_matches_a_simulation_on_random_cases(seed):
    rng = np.random.default_rng(100 + seed)
    c = int(rng.integers(3, 11))
    vis = _random_visibility(rng, c, 80, 5, p_seen=0.75, p_flip=0.08)
    cams = _random_cameras(rng, c)
    sigma = rng.uniform(2e-4, 2e-3, c)
    frame, marker = jp.changes(vis)
    # a marker moving 1 cm a frame
    before = rng.uniform(-1, 1, (len(frame), 3)) + [0, 0, 1]
    step = rng.normal(size=(len(frame), 3))
    after = before + 0.01 * step / np.linalg.norm(step, axis=1, keepdims=True)
    _check_against_simulation(vis, before, after, frame, marker, cams, sigma, draws=150, seed=seed)


def _real_case(lab, layout, trials, seed, draws=120):
    segs = [segments_for(t, lab.body) for t in trials]
    vis = visibility(layout, trials, lab=lab, target=layout.target, segments=segs, obstacles=lab.obstacles, warn=False)
    frame, marker = jp.changes(vis)
    after = jp.change_points(vis, trials, frame, marker)
    before = jp.change_points(vis, trials, frame - 1, marker)
    sigma = jp.ray_error_rad(layout, lab)
    return _check_against_simulation(vis, before, after, frame, marker, layout.positions, sigma, draws=draws, seed=seed)


@pytest.mark.twins
def test_the_formula_matches_a_simulation_on_the_bundled_gait_lab():
    # the Vicon calibration's ten cameras (their own IMAGE_ERROR) on the bundled walks
    lab = camplace.load_lab(EXAMPLES / "calibration" / "lab.yaml")
    layout = camplace.read_layout(EXAMPLES / "calibration" / "gait-lab.xcp", lab).layout
    trials = [camplace.load_trial(EXAMPLES / "trials" / f"{n}.c3d") for n in ("walk01", "stairs01")]
    _real_case(lab, layout, trials, seed=1)


@pytest.mark.twins
def test_the_formula_matches_a_simulation_on_a_real_recording(real_data):
    path = real_data / "cgm2-web-report-uploader" / "TestFiles" / "ClinicalGaitExample" / "Gait - CGM2 1.c3d"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    lab = camplace.load_lab(ROOT / "configs" / "gait-lab.yaml")
    trial = camplace.load_trial(path, lab=lab)
    if not lab.cameras:
        pytest.skip("configs/gait-lab.yaml has no cameras")
    layout = Layout(lab.cameras, target=lab.aim_point(), name="gait-lab")
    _real_case(lab, layout, [trial], seed=2, draws=80)


def test_evaluate_figures_come_from_the_one_visibility_run():
    lab = camplace.load_lab(EXAMPLES / "calibration" / "lab.yaml")
    layout = camplace.read_layout(EXAMPLES / "calibration" / "gait-lab.xcp", lab).layout
    trials = [camplace.load_trial(EXAMPLES / "trials" / "walk01.c3d")]
    segs = [segments_for(t, lab.body) for t in trials]
    vis = visibility(layout, trials, lab=lab, target=layout.target, segments=segs, obstacles=lab.obstacles, warn=False)
    fig = jp.layout_jumps(vis, layout, trials, lab)
    assert fig.transitions + fig.unreconstructed == int(vis.set_changes().sum()) > 0
    assert fig.transitions > 0 and 0 < fig.median_mm < fig.max_mm


# ----------------------------------------------------------------------------- the commands

CAL = EXAMPLES / "calibration"


def test_evaluate_reports_the_jumps_in_its_json_text_and_report(tmp_path, capsys):
    from camplace.cli import main

    args = ["-q", "evaluate", str(CAL / "gait-lab.xcp"), str(EXAMPLES / "trials" / "walk01.c3d"), "--lab", str(CAL / "lab.yaml")]
    assert main([*args, "--jump-mm", "0.4", "--out", str(tmp_path / "e"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    j = out["jumps"]
    assert j["threshold_mm"] == 0.4 and set(j["above_mm"]) == {"0.5", "1", "2", "0.4"}
    assert j["above_mm"]["0.4"] == j["above_threshold"] >= j["above_mm"]["0.5"] >= j["above_mm"]["1"]
    assert sum(m["transitions"] for m in j["markers"]) == j["transitions"] > 0
    assert "Trajectory jumps at camera drop-in and drop-out" in (tmp_path / "e" / "report.html").read_text(encoding="utf-8")
    saved = (tmp_path / "e" / "layout.yaml").read_text(encoding="utf-8")
    assert "jumps:" in saved and "ray_error_deg:" in saved
    assert main([*args, "--out", str(tmp_path / "f")]) == 0
    assert "trajectory jumps: " in capsys.readouterr().out


def test_evaluate_and_compare_refuse_a_bad_threshold(tmp_path, capsys):
    from camplace.cli import main

    trial = str(EXAMPLES / "trials" / "walk01.c3d")
    for cmd in (["evaluate", str(CAL / "gait-lab.xcp"), trial], ["compare", str(CAL / "gait-lab.xcp"), trial]):
        assert main(["-q", *cmd, "--lab", str(CAL / "lab.yaml"), "--jump-mm", "0", "--out", str(tmp_path / "x")]) == 2
        assert "--jump-mm: " in capsys.readouterr().err


def test_compare_puts_the_jumps_beside_the_transitions(tmp_path):
    from camplace.assess.compare import compare as run

    lab = camplace.load_lab(CAL / "lab.yaml")
    trial = camplace.load_trial(EXAMPLES / "trials" / "walk01.c3d", lab)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cmp = run([str(CAL / "gait-lab.xcp"), str(CAL / "gait-lab.qca.txt")], [trial], lab, jump_mm=0.5)
    rows = cmp.headline()
    for row, jumps, vis, layout in zip(rows, cmp.jumps, cmp.visibility, cmp.layouts):
        assert row["jump_mm"] == 0.5 and row["jumps_above"] == jumps.above_threshold == dict(jumps.above)[0.5]
        keys = list(row)
        assert keys.index("jumps_above") == keys.index("transitions") + 2
        assert jumps == jp.layout_jumps(vis, layout, [trial], lab, 0.5)
    # the same cameras: the Vicon file's own, smaller image error, against the lab's 0.2 px for the Qualisys file
    vicon, qualisys = cmp.jumps
    assert vicon.transitions == qualisys.transitions and vicon.median_mm < qualisys.median_mm
    summary = cmp.summary()
    assert summary["layouts"][0]["jumps"]["threshold_mm"] == 0.5 and summary["table"][0]["jumps_above"] == rows[0]["jumps_above"]
