"""What a solve or an evaluation found, as typed records carried by :class:`~camplace.model.Layout`.

:class:`SolveInfo` (the summed-occlusion solve), :class:`CoverageInfo` (the coverage
solve, with :class:`RobustFigures` for the robust one), :class:`EvaluationInfo` (a
layout scored against a map) and :class:`RecordedInfo` (what a layout file records of
the solve that wrote it).  Each ``to_dict()`` gives the plain mapping the layout file,
the JSON outputs and the reports show, its keys in a fixed order; nested blocks
(:class:`TierTable`, :class:`Violation`, :class:`Alternative`, :class:`CoverageFigures`,
:class:`FailureFigures`, :class:`JumpFigures`) are records of their own.  The separation table (per camera:
azimuth, elevation, neighbours) is a mapping of camera name to :class:`SeparationRow`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Neighbour:
    """An adjacent camera and the angle to it [degrees]: ``side`` 'clockwise' or
    'counter-clockwise' (azimuth order around the target) or 'nearest' (3-D)."""

    name: str
    side: str
    deg: float

    def to_dict(self) -> dict:
        return {"name": self.name, "side": self.side, "deg": self.deg}


@dataclass(frozen=True)
class SeparationRow:
    """One camera of the separation table: its azimuth and elevation about the target
    [degrees], its adjacent cameras and the smallest angle to one (NaN alone)."""

    azimuth_deg: float
    elevation_deg: float
    neighbours: tuple[Neighbour, ...] = ()
    nearest_deg: float = float("nan")

    def to_dict(self) -> dict:
        return {
            "azimuth_deg": self.azimuth_deg,
            "elevation_deg": self.elevation_deg,
            "neighbours": [n.to_dict() for n in self.neighbours],
            "nearest_deg": self.nearest_deg,
        }


#: The per-camera separation table: camera name -> its row.
SeparationTable = Mapping[str, SeparationRow]


def _table(table: SeparationTable) -> dict:
    return {name: row.to_dict() for name, row in table.items()}


@dataclass(frozen=True)
class Tier:
    """One height tier of a layout: its cameras in azimuth order, the azimuth angle
    [degrees] from each to the next counter-clockwise and the smallest of them (NaN
    for fewer than two cameras)."""

    label: str
    cameras: tuple[str, ...]
    gaps_deg: tuple[float, ...]
    min_gap_deg: float

    def to_dict(self) -> dict:
        return {"label": self.label, "cameras": list(self.cameras), "gaps_deg": list(self.gaps_deg), "min_gap_deg": self.min_gap_deg}


@dataclass(frozen=True)
class TierTable:
    """A layout by height tier: the tiers, the cameras in none, and the required and the
    smallest 3-D angle between two lines of sight [degrees]."""

    tiers: tuple[Tier, ...]
    untiered: tuple[str, ...]
    min_sight_deg: float
    min_sight_found: float

    def to_dict(self) -> dict:
        return {
            "tiers": [t.to_dict() for t in self.tiers],
            "untiered": list(self.untiered),
            "min_sight_deg": self.min_sight_deg,
            "min_sight_found": self.min_sight_found,
        }


@dataclass(frozen=True)
class Violation:
    """Two cameras closer than a rule allows: their angle, the minimum and the rule
    (a separation measure, 'within a tier' or 'lines of sight')."""

    cameras: tuple[str, str]
    deg: float
    min_deg: float
    rule: str

    def to_dict(self) -> dict:
        return {"cameras": tuple(self.cameras), "deg": self.deg, "min_deg": self.min_deg, "rule": self.rule}


@dataclass(frozen=True)
class Alternative:
    """A next-best distinct layout of a summed solve: its cost, relative to the optimum,
    its cameras (Camera records) and the names of the cameras it moves."""

    cost: float
    relative: float
    cameras: tuple
    moved: tuple[str, ...]

    def to_dict(self) -> dict:
        return {"cost": self.cost, "relative": self.relative, "cameras": tuple(self.cameras), "moved": list(self.moved)}


@dataclass(frozen=True)
class CoverageFigures:
    """Exact coverage figures of a layout over every frame of some trials: the (valid)
    marker-frames, those seen by fewer than ``min_cameras`` cameras (N), by exactly N
    and by fewer than N + 1, the transitions (a camera gaining or losing a marker), and
    the widest angle between two cameras seeing a marker-frame: its median [degrees]
    and the share below 30 degrees [%] (NaN when no marker-frame is seen twice)."""

    min_cameras: int
    marker_frames: int
    below: int
    exactly: int
    below_next: int
    transitions: int
    widest_angle_median_deg: float
    widest_angle_below_30_pct: float

    def to_dict(self) -> dict:
        n = self.min_cameras
        return {
            "marker_frames": self.marker_frames,
            f"below_{n}": self.below,
            f"exactly_{n}": self.exactly,
            f"below_{n + 1}": self.below_next,
            "transitions": self.transitions,
            "widest_angle_median_deg": self.widest_angle_median_deg,
            "widest_angle_below_30_pct": self.widest_angle_below_30_pct,
        }


@dataclass(frozen=True)
class CameraFailure:
    """One camera's failure: the marker-frames below N cameras without it, and what its
    failure loses (``below`` minus the layout's with every camera working)."""

    name: str
    below: float
    loss: float

    def to_dict(self) -> dict:
        return {"name": self.name, "below": self.below, "loss": self.loss}


@dataclass(frozen=True)
class FailureFigures:
    """The failure of one camera (:mod:`camplace.optimise.failure`): N (``min_cameras``),
    the (weighted) marker-frames, those below N with every camera working, per camera
    its failure, and the camera whose failure loses most (None when none loses
    anything) with its figures; ``trials``: the same per trial, when asked for.
    Counts are ints when no weights were given."""

    min_cameras: int
    marker_frames: float
    below: float
    cameras: tuple[CameraFailure, ...]
    worst: str | None
    worst_below: float
    worst_loss: float
    trials: Mapping[str, FailureFigures] | None = None

    def to_dict(self) -> dict:
        out = {
            "min_cameras": self.min_cameras,
            "marker_frames": self.marker_frames,
            "below": self.below,
            "cameras": [c.to_dict() for c in self.cameras],
            "worst": self.worst,
            "worst_below": self.worst_below,
            "worst_loss": self.worst_loss,
        }
        if self.trials is not None:
            out["trials"] = {name: f.to_dict() for name, f in self.trials.items()}
        return out


@dataclass(frozen=True)
class MarkerJumps:
    """One marker's predicted trajectory jumps (:mod:`camplace.visibility.jumps`):
    ``transitions`` the frames at which the set of cameras seeing it changes with at
    least 2 cameras on both sides (each has a predicted RMS jump), ``unreconstructed``
    the changes to or from fewer than 2 (the trajectory starts or ends a gap there: no
    jump is defined), ``above`` the jumps above the threshold, and the jumps' median,
    95th percentile and largest [mm] (None without a transition)."""

    label: str
    transitions: int
    unreconstructed: int
    above: int
    median_mm: float | None
    p95_mm: float | None
    max_mm: float | None

    def to_dict(self) -> dict:
        return {
            "label": self.label,
            "transitions": self.transitions,
            "unreconstructed": self.unreconstructed,
            "above": self.above,
            "median_mm": self.median_mm,
            "p95_mm": self.p95_mm,
            "max_mm": self.max_mm,
        }


@dataclass(frozen=True)
class JumpFigures:
    """A layout's predicted trajectory jumps at every camera drop-in and drop-out
    (:func:`camplace.visibility.jumps.layout_jumps`): the threshold [mm], the
    marker-frames with a jump (``transitions``) and without one (``unreconstructed``:
    to or from fewer than 2 cameras), ``above``: (threshold [mm], marker-frames with a
    larger jump) for 0.5, 1 and 2 mm and the threshold, the jumps' median, 95th
    percentile, largest and RMS [mm] (None without a transition), and per marker."""

    threshold_mm: float
    transitions: int
    unreconstructed: int
    above: tuple[tuple[float, int], ...]
    median_mm: float | None
    p95_mm: float | None
    max_mm: float | None
    rms_mm: float | None
    markers: tuple[MarkerJumps, ...] = ()

    @property
    def above_threshold(self) -> int:
        """Marker-frames whose predicted jump exceeds ``threshold_mm``."""
        return dict(self.above)[self.threshold_mm]

    def to_dict(self, markers: bool = True) -> dict:
        """Plain data; ``markers=False`` leaves out the per-marker figures (layout files)."""
        out = {
            "threshold_mm": self.threshold_mm,
            "transitions": self.transitions,
            "unreconstructed": self.unreconstructed,
            "above_threshold": self.above_threshold,
            "above_mm": {f"{mm:g}": n for mm, n in self.above},
            "median_mm": self.median_mm,
            "p95_mm": self.p95_mm,
            "max_mm": self.max_mm,
            "rms_mm": self.rms_mm,
        }
        if markers:
            out["markers"] = [m.to_dict() for m in self.markers]
        return out


def _tiers_entry(tiers: TierTable | None) -> dict:
    return {} if tiers is None else {"tiers": tiers.to_dict()}


@dataclass(frozen=True)
class SolveInfo:
    """How a summed-occlusion solve found its layout (:func:`camplace.optimise.solve_layout`).

    ``objective`` is the summed cost of every camera, ``objective_placed`` that of the
    placed ones; ``time_s`` the MILP stages, ``time_total_s`` with the candidates;
    ``min_separation_found`` the smallest azimuth gap within a tier when ``tiers`` (the
    tier rule applies) is set.
    """

    status: str
    objective: float
    objective_placed: float
    gap: float
    time_s: float
    time_total_s: float
    solver: str
    n_candidates: int
    n_constraints: int
    n_variables: int
    n_solves: int
    separation: str
    min_separation_deg: float
    min_separation_found: float
    statistic: str
    spacing: float
    fov_deg: float | None
    layers: tuple[str, ...]
    tie_tolerance: float
    spread: Mapping[str, Any]
    alternatives: tuple[Alternative, ...]
    alternative_radius: float
    stable: tuple[str, ...]
    notes: tuple[str, ...]
    cameras: SeparationTable
    tiers: TierTable | None = None
    solved_on: tuple[str, ...] = ()
    objective_kind: str = "summed"
    violations: tuple[Violation, ...] = ()

    def to_dict(self) -> dict:
        return {
            "status": self.status,
            "objective": self.objective,
            "objective_placed": self.objective_placed,
            "gap": self.gap,
            "time_s": self.time_s,
            "time_total_s": self.time_total_s,
            "solver": self.solver,
            "n_candidates": self.n_candidates,
            "n_constraints": self.n_constraints,
            "n_variables": self.n_variables,
            "n_solves": self.n_solves,
            "separation": self.separation,
            "min_separation_deg": self.min_separation_deg,
            "min_separation_found": self.min_separation_found,
            "statistic": self.statistic,
            "spacing": self.spacing,
            "fov_deg": self.fov_deg,
            "layers": list(self.layers),
            "tie_tolerance": self.tie_tolerance,
            "spread": dict(self.spread),
            "alternatives": [a.to_dict() for a in self.alternatives],
            "alternative_radius": self.alternative_radius,
            "stable": list(self.stable),
            "notes": list(self.notes),
            "solved_on": list(self.solved_on),
            "cameras": _table(self.cameras),
            **_tiers_entry(self.tiers),
        }


@dataclass(frozen=True)
class RobustFigures:
    """The robust solve's own figures: the worst single camera failure (weighted
    marker-frames below N on the rows solved), the programme's rounds, what it modelled
    (cameras, rows) and the exact one-failure figures over every frame
    (:func:`camplace.optimise.failure.layout_failures`)."""

    worst_failure: float
    rounds: int
    modelled_cameras: int
    modelled_rows: int
    failure: FailureFigures

    def to_dict(self) -> dict:
        return {
            "robust": True,
            "worst_failure": self.worst_failure,
            "robust_rounds": self.rounds,
            "robust_modelled": {"cameras": self.modelled_cameras, "rows": self.modelled_rows},
            "failure": self.failure.to_dict(),
        }


@dataclass(frozen=True)
class CoverageInfo:
    """How a coverage solve found its layout (:func:`camplace.optimise.solve_coverage`;
    with ``robust``, :func:`camplace.optimise.robust.solve_robust`, whose ``objective``,
    ``bound``, ``gap``, ``status`` and ``local_search_best`` are those of the worst
    single failure).  ``full``: the exact coverage figures over every frame
    (:func:`camplace.optimise.coverage.layout_coverage`)."""

    status: str
    objective: float
    uncovered: float
    bound: float
    gap: float
    gap_units: str
    source: str
    local_search_best: float
    local_search_restarts: int
    local_search_median_s: float
    min_cameras: int
    margin: float
    expected: float
    perturb: bool
    stride: int
    tier2: float
    occlusion: float
    full: CoverageFigures
    solved_on: tuple[str, ...]
    time_s: float
    time_visibility_s: float
    time_milp_s: float
    time_local_search_s: float
    time_total_s: float
    solver: str
    n_candidates: int
    n_model_candidates: int
    n_marker_frames: int
    n_rows: int
    n_rows_used: int
    lazy_rounds: int
    separation: str
    min_separation_deg: float
    min_separation_found: float
    statistic: str
    spacing: float
    fov_deg: float | None
    layers: tuple[str, ...]
    notes: tuple[str, ...]
    cameras: SeparationTable
    robust: RobustFigures | None = None
    tiers: TierTable | None = None
    objective_kind: str = "coverage"
    #: what the local search's last tier does (the summed solve's spread record)
    spread: Mapping[str, Any] = field(default_factory=lambda: {"stage": "tier 4 of the local search"})
    alternatives: tuple[Alternative, ...] = ()
    violations: tuple[Violation, ...] = ()

    @property
    def n_constraints(self) -> int:
        return self.n_rows_used

    def to_dict(self) -> dict:
        return {
            "objective_kind": self.objective_kind,
            "status": self.status,
            "objective": self.objective,
            "uncovered": self.uncovered,
            "bound": self.bound,
            "gap": self.gap,
            "gap_units": self.gap_units,
            "source": self.source,
            "local_search_best": self.local_search_best,
            "local_search_restarts": self.local_search_restarts,
            "local_search_median_s": self.local_search_median_s,
            "min_cameras": self.min_cameras,
            "margin": self.margin,
            "expected": self.expected,
            "perturb": self.perturb,
            "stride": self.stride,
            "tier2": self.tier2,
            "occlusion": self.occlusion,
            "full": self.full.to_dict(),
            "solved_on": list(self.solved_on),
            "time_s": self.time_s,
            "time_visibility_s": self.time_visibility_s,
            "time_milp_s": self.time_milp_s,
            "time_local_search_s": self.time_local_search_s,
            "time_total_s": self.time_total_s,
            "solver": self.solver,
            "n_candidates": self.n_candidates,
            "n_model_candidates": self.n_model_candidates,
            "n_marker_frames": self.n_marker_frames,
            "n_rows": self.n_rows,
            "n_rows_used": self.n_rows_used,
            "n_constraints": self.n_constraints,
            "lazy_rounds": self.lazy_rounds,
            "separation": self.separation,
            "min_separation_deg": self.min_separation_deg,
            "min_separation_found": self.min_separation_found,
            "statistic": self.statistic,
            "spacing": self.spacing,
            "fov_deg": self.fov_deg,
            "layers": list(self.layers),
            "alternatives": [a.to_dict() for a in self.alternatives],
            "spread": dict(self.spread),
            "notes": list(self.notes),
            "cameras": _table(self.cameras),
            **({} if self.robust is None else self.robust.to_dict()),
            **_tiers_entry(self.tiers),
        }


@dataclass(frozen=True)
class EvaluationInfo:
    """A given layout scored against a map (:func:`camplace.optimise.evaluate_layout`):
    the summed score of its cameras, its separations, the pairs closer than the minimum,
    the tier table when the tier rule applies and, with trials, the failure of one
    camera (:func:`camplace.optimise.failure.layout_failures`) and the predicted
    trajectory jumps (:func:`camplace.visibility.jumps.layout_jumps`; the layout file
    keeps their totals)."""

    objective: float
    statistic: str
    spacing: float
    fov_deg: float | None
    layers: tuple[str, ...]
    separation: str
    min_separation_deg: float
    min_separation_found: float
    violations: tuple[Violation, ...]
    n_candidates: int
    cameras: SeparationTable
    tiers: TierTable | None = None
    failure: FailureFigures | None = None
    solved_on: tuple[str, ...] = ()
    objective_kind: str = "evaluated"
    jumps: JumpFigures | None = None
    alternatives: tuple[Alternative, ...] = ()
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {
            "evaluated": True,
            "objective": self.objective,
            "statistic": self.statistic,
            "spacing": self.spacing,
            "fov_deg": self.fov_deg,
            "layers": list(self.layers),
            "separation": self.separation,
            "min_separation_deg": self.min_separation_deg,
            "min_separation_found": self.min_separation_found,
            "violations": [v.to_dict() for v in self.violations],
            "n_candidates": self.n_candidates,
            **({"solved_on": list(self.solved_on)} if self.solved_on else {}),
            "cameras": _table(self.cameras),
            **_tiers_entry(self.tiers),
            **({} if self.failure is None else {"failure": self.failure.to_dict()}),
            **({} if self.jumps is None else {"jumps": self.jumps.to_dict(markers=False)}),
        }


@dataclass(frozen=True)
class RecordedInfo:
    """What a layout file records of the solve that wrote it and camplace reads back:
    the trials it was solved on (compare and evaluate tell them from held-out ones)."""

    solved_on: tuple[str, ...] = ()
    objective_kind: str = "recorded"
    alternatives: tuple[Alternative, ...] = ()
    violations: tuple[Violation, ...] = ()
    cameras: SeparationTable = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @classmethod
    def from_dict(cls, block) -> RecordedInfo:
        """The record of a layout file's ``solver:`` block (any camplace version's; keys
        it does not know, or a block that is not a mapping, are ignored)."""
        solved = block.get("solved_on") if isinstance(block, Mapping) else None
        return cls(solved_on=tuple(str(t) for t in solved) if isinstance(solved, list) else ())

    def to_dict(self) -> dict:
        return {"solved_on": list(self.solved_on)} if self.solved_on else {}


#: The record a :class:`~camplace.model.Layout` carries of how it was found or scored.
LayoutInfo = SolveInfo | CoverageInfo | EvaluationInfo | RecordedInfo
