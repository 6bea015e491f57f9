"""One entry point for every objective: a map or trials, and a lab, to a recommended layout."""

from __future__ import annotations

from camplace.config import schema
from camplace.errors import ConfigError
from camplace.mapping.occlusion import Progress, map_for
from camplace.model import Lab, Layout, OcclusionMap, Trial
from camplace.optimise.coverage import solve_coverage
from camplace.optimise.milp import solver_output
from camplace.optimise.robust import solve_robust
from camplace.optimise.summed import solve_layout


def solve(
    map_or_trials,
    lab: Lab | None = None,
    cameras: int = 3,
    *,
    weights=None,
    normalise: bool | None = None,
    layers=None,
    progress: Progress | None = None,
    objective: str | None = None,
    trials=None,
    **options,
) -> Layout:
    """Recommend a layout of ``cameras`` cameras from an occlusion map or from trials.

    Parameters
    ----------
    map_or_trials : OcclusionMap, Trial or sequence of Trial
        A map from :func:`occlusion_map`, or trials to map first.
    lab : Lab, optional
        Mounting rules, existing cameras, separation; default :func:`default_lab`.
    cameras : int
        Total number of cameras (kept ones included).
    weights, normalise, layers, progress
        As for :func:`occlusion_map` when trials are given (``layers`` also picks the
        layers a given map counts).
    objective : {'summed-occlusion', 'coverage'}, optional
        What is optimised (default ``lab.objective``): the paper's summed occlusion, or
        the fewest marker-frames seen by fewer than ``min_cameras`` cameras
        (:func:`camplace.optimise.coverage.solve_coverage`; needs trials, not a map).
    trials : sequence of Trial, optional
        With a map, the trials the coverage objective is solved on (default: the trials
        given instead of a map).
    **options
        Passed to :func:`camplace.optimise.solve_layout`: ``keep``,
        ``min_separation_deg``, ``separation``, ``spacing``, ``statistic``, ``solver``,
        ``time_limit``, ``alternatives``; with the coverage objective to
        :func:`~camplace.optimise.coverage.solve_coverage` (``min_cameras``, ``fov_deg``,
        ``stride``, ``margin``, ``expected``, ``perturb``, ...), and with ``robust``
        (the worst single camera failure first) to
        :func:`~camplace.optimise.robust.solve_robust`; ``verbose=True`` lets the MILP
        solver print its log (default: nothing on stdout or stderr from the solvers).

    Returns
    -------
    Layout
    """
    lab, omap = map_for(map_or_trials, lab, weights=weights, normalise=normalise, layers=layers, progress=progress)
    with solver_output(bool(options.pop("verbose", False))):
        return _solve(map_or_trials, lab, omap, cameras, weights, objective, trials, options)


def _solve(map_or_trials, lab, omap, cameras, weights, objective, trials, options) -> Layout:
    if objective is None:
        objective = lab.objective
    robust = options.pop("robust", False)
    if objective == "coverage":
        if trials is None:
            if isinstance(map_or_trials, OcclusionMap):
                raise ConfigError("objective coverage: needs the trials (a map holds no marker positions); pass trials, not a map")
            trials = [map_or_trials] if isinstance(map_or_trials, Trial) else list(map_or_trials)
        options.setdefault("min_cameras", lab.min_cameras)
        solver = solve_robust if robust else solve_coverage
        return solver(omap, lab, list(trials), cameras, weights=weights, **options)
    if robust:  # the failure of one camera is a coverage figure
        raise ConfigError("robust: needs the coverage objective, not summed-occlusion; expected objective='coverage'")
    if objective != "summed-occlusion":
        raise ConfigError(f"objective: {objective!r} is not allowed; expected one of {', '.join(schema.choices('separation.objective'))}")
    return solve_layout(omap, lab, cameras, **options)
