"""The options of the commands, as small frozen dataclasses.

Each field is named after its command-line flag (``--min-separation`` is
``min_separation``) and every check says the flag, so a notebook and the command line
get the same one-line errors.  Defaults, choices and ranges are the config schema's
option fields (:mod:`camplace.config.schema`), checked by
:func:`camplace.config.validate.check_option`: a field left None takes the schema's
default, or the lab's setting where the lab has one.  This module imports nothing
heavy (the command line's parser reads it).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from camplace.config import schema
from camplace.config.validate import check_option, check_scheduler
from camplace.errors import ConfigError


def scales() -> tuple[str, ...]:
    """The map picture's gray scales (the schema's ``--scale`` choices)."""
    return schema.choices("--scale")


def lost_rules() -> tuple[str, ...]:
    """What a merged pair loses (the schema's ``--lost`` choices)."""
    return schema.choices("--lost")


def objectives() -> tuple[str, ...]:
    """What the solve optimises (the schema's ``separation.objective`` choices)."""
    return schema.choices("separation.objective")


def separation_measures() -> tuple[str, ...]:
    """How camera separation is measured (the schema's ``separation.measure`` choices)."""
    return schema.choices("separation.measure")


#: How many next-best layouts ``solve`` reports at most: each one is a further solve.
MAX_ALTERNATIVES = schema.MAX_ALTERNATIVES

#: At most this many candidate positions (mountable area / spacing squared).
MAX_CANDIDATES = schema.MAX_SOLVE_CANDIDATES

#: The candidate statistics.
STATISTICS = schema.choices("--statistic")


# ----------------------------------------------------------------------------- checks


def parse_frames(text: str | None):
    """``START:STOP:STEP`` (Python slice meaning, any part may be empty) -> triple."""
    if text is None:
        return None
    parts = text.split(":")
    if not 1 <= len(parts) <= 3:
        raise ConfigError(f"--frames: {text!r} is not START:STOP:STEP; expected e.g. 0:300:2 or ::5")
    try:
        values = [int(p) if p.strip() else None for p in parts]
    except ValueError:
        raise ConfigError(f"--frames: {text!r} is not START:STOP:STEP; expected integers, e.g. 0:300:2") from None
    if len(values) == 1:  # a single number means "the first N frames"
        values = [None, values[0], None]
    values += [None] * (3 - len(values))
    if values[2] is not None and values[2] <= 0:
        raise ConfigError(f"--frames: step {values[2]} must be a positive integer")
    return tuple(values)


#: What ``--fov`` takes, as its errors say it.
FOV_EXPECTED = (
    "DEG, a cone's full angle > 0 and <= 360, or H,V, a lens's horizontal and vertical angles "
    "as the lab's camera.fov, each > 0 and < 180 [degrees]"
)


def parse_fov(value) -> float | tuple[float, float] | None:
    """``--fov``: one number (``"60"``, 60) is a circular cone of that full angle [degrees]
    in (0, 360], aimed at the target; two (``"44.8,33.7"``, (44.8, 33.7)) are a lens, the
    horizontal and vertical field of view [degrees], each in (0, 180): what ``camera:
    {fov: [h, v]}`` in a lab file means.  None: not given.

    >>> parse_fov("60"), parse_fov("44.8, 33.7"), parse_fov(None)
    (60.0, (44.8, 33.7), None)
    """
    if value is None:
        return None
    if isinstance(value, str):
        parts = [t.strip() for t in value.split(",")]
    elif isinstance(value, (list, tuple)):
        parts = list(value)
    else:
        return check_option("--fov", value)
    try:
        numbers_ = [float(t) for t in parts]
    except (TypeError, ValueError):
        raise ConfigError(f"--fov: {value!r} is not a field of view; expected {FOV_EXPECTED}") from None
    if len(numbers_) == 1 and isinstance(value, str):
        return check_option("--fov", numbers_[0])
    if len(numbers_) != 2:
        raise ConfigError(f"--fov: {value!r} is not a field of view ({len(numbers_)} numbers); expected {FOV_EXPECTED}")
    if not all(math.isfinite(a) and 0 < a < 180 for a in numbers_) or any(isinstance(t, bool) for t in parts):
        raise ConfigError(f"--fov: {value!r} is not allowed: a lens's angles are each > 0 and < 180 [degrees]; expected {FOV_EXPECTED}")
    return numbers_[0], numbers_[1]


def split_fov(value) -> tuple[float | None, tuple[float, float] | None]:
    """``--fov`` as (cone, lens): one number is the cone, two the lens (:func:`parse_fov`)."""
    fov = parse_fov(value)
    return (None, fov) if isinstance(fov, tuple) else (fov, None)


def frames_text(frames) -> str:
    """A frame selection as the user would type it (``0:10:2``; ``all`` for None)."""
    if frames is None:
        return "all"
    start, stop, step = frames
    if start is None and step is None and stop is not None:
        return str(stop)
    text = ":".join("" if v is None else str(v) for v in (start, stop, step))
    return text[:-1] if step is None else text


def _globs(value, flag: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, str):
        value = value.split(",")
    try:
        items = tuple(value)
    except TypeError:
        raise ConfigError(f"{flag}: {value!r} is not a list of label globs; expected e.g. ('LASI', 'R*')") from None
    if not all(isinstance(g, str) for g in items):
        raise ConfigError(f"{flag}: {value!r} is not a list of label globs; expected strings")
    return tuple(g.strip() for g in items if g.strip())


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


def _set_fov(obj) -> None:
    """An option object's ``fov`` (one number: the cone) and ``lens`` (two: the lens,
    given as ``lens`` or as a two-number ``fov``)."""
    cone, lens = split_fov(obj.fov)
    if obj.lens is not None:
        given = split_fov(tuple(obj.lens) if isinstance(obj.lens, (list, tuple)) else obj.lens)[1]
        if given is None:
            raise ConfigError(f"--fov: lens {obj.lens!r} is not a lens; expected H,V, each > 0 and < 180 [degrees]")
        if lens is not None and lens != given:
            raise ConfigError(f"--fov: {obj.fov!r} and lens {obj.lens!r} are two lenses; expected one")
        lens = given
    _set(obj, "fov", cone)
    _set(obj, "lens", lens)


# ----------------------------------------------------------------------------- options


@dataclass(frozen=True)
class TrialSelection:
    """Which frames and markers of every trial file to use (``--frames``, ``--include``,
    ``--exclude``); empty means the lab's selection (else everything).

    ``frames`` is ``(start, stop, step)`` with Python slice meaning (any part None) or
    the text ``"START:STOP:STEP"``; ``include`` / ``exclude`` are marker label globs.
    """

    frames: tuple | str | None = None
    include: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()

    def __post_init__(self):
        frames = self.frames
        if isinstance(frames, str):
            frames = parse_frames(frames)
        elif frames is not None:
            try:
                frames = tuple(frames)
            except TypeError:
                frames = None, None, None, None  # rejected below
            ok = len(frames) == 3 and all(v is None or (isinstance(v, numbers.Integral) and not isinstance(v, bool)) for v in frames)
            if not ok or (frames[2] is not None and frames[2] <= 0):
                raise ConfigError(
                    f"--frames: {self.frames!r} is not allowed; expected (start, stop, step), whole numbers or None, step > 0"
                )
            frames = tuple(None if v is None else int(v) for v in frames)
        _set(self, "frames", frames)
        _set(self, "include", _globs(self.include, "--include"))
        _set(self, "exclude", _globs(self.exclude, "--exclude"))

    def report(self) -> dict:
        """The selection as the report's inputs table shows it."""
        return {
            "frames": frames_text(self.frames),
            "markers": f"include {','.join(self.include) or 'all'}; exclude {','.join(self.exclude) or 'none'}",
        }


@dataclass(frozen=True)
class MapOptions:
    """How trials make a map and how it is drawn (``--trial-weights``, ``--normalise``,
    ``--volume``, ``--scale``, ``--layers``).

    ``weights``: one per trial, or trial-name glob -> weight (None: the lab's, else 1);
    ``normalise``: divide each trial's counts by its frames (None: the lab's setting);
    ``volume``: also map the capture volume's surfaces; ``scale``: gray scale of the
    picture, one of :data:`camplace.render.plots.SCALES` (None: the first, linear as in the
    paper); ``layers``: the layers counted, some of :data:`camplace.model.LAYERS` as a
    sequence or ``"merges,body"`` (None: all three when mapping trials, every layer a
    map file holds with ``--map``; ``"merges"`` alone is the paper's map).
    ``jobs`` (``--jobs``): trials mapped at once in processes of their own (None: every
    core when the trials are big enough to gain from it, else 1); ``scheduler``
    (``--scheduler``): a Dask scheduler's address, or a ``distributed.Client``, that
    maps the trials on its cluster (None: the lab's ``scheduler``, else this machine);
    ``scheduler_timeout`` (``--scheduler-timeout``): the seconds it has to take the
    connection and answer (None: the lab's ``scheduler_timeout``).
    """

    weights: Sequence[float] | Mapping[str, float] | None = None
    normalise: bool | None = None
    volume: bool = False
    scale: str | None = None
    layers: tuple[str, ...] | str | None = None
    jobs: int | None = None
    scheduler: object = None
    scheduler_timeout: float | None = None

    def __post_init__(self):
        if self.layers is not None:
            from camplace.model import check_layers

            _set(self, "layers", check_layers(self.layers, "--layers"))
        _set(self, "scale", check_option("--scale", schema.default("--scale") if self.scale is None else self.scale))
        check_option("--jobs", self.jobs)
        if isinstance(self.scheduler, str):
            _set(self, "scheduler", check_scheduler(self.scheduler, "--scheduler"))
        _set(self, "scheduler_timeout", check_option("--scheduler-timeout", self.scheduler_timeout))
        if isinstance(self.weights, Mapping):
            _set(self, "weights", dict(self.weights))
        elif self.weights is not None:
            _set(self, "weights", tuple(self.weights))


def scheduler_for(mapping: MapOptions, lab):
    """Where the trials are mapped: ``--scheduler``, else the lab's ``scheduler`` (None:
    on this machine)."""
    return mapping.scheduler if mapping.scheduler is not None else getattr(lab, "scheduler", None)


def scheduler_timeout_for(mapping: MapOptions, lab) -> float:
    """The seconds a Dask scheduler has to answer: ``--scheduler-timeout``, else the
    lab's ``scheduler_timeout``."""
    if mapping.scheduler_timeout is not None:
        return mapping.scheduler_timeout
    return getattr(lab, "scheduler_timeout", schema.default("scheduler_timeout"))


@dataclass(frozen=True)
class ScoreOptions:
    """How candidate positions are laid out and layouts scored (``--spacing``,
    ``--statistic``, ``--separation``, ``--min-separation``, ``--fov``, ``--jump-mm``);
    None: the lab's setting.  ``jump_mm`` [mm] > 0: the threshold of a large predicted
    trajectory jump (``evaluate``; None: the schema's 1 mm).

    ``spacing`` [m] > 0; ``statistic`` one of :data:`STATISTICS` (None: the schema's
    default, mean); ``separation`` one of :func:`separation_measures`;
    ``min_separation`` [degrees] in [0, 180]; ``fov`` [degrees] in (0, 360]: the
    cameras' circular field of view, each candidate aimed at the target paying for the
    marker samples outside it, in place of the lab's default lens (None: unlimited; solve
    and evaluate); ``lens``: (h, v) [degrees], each in (0, 180), in place of the lab's
    ``camera.fov`` (None: the lab's).  ``fov`` given as two numbers (``"44.8,33.7"``,
    ``--fov H,V``) is the lens (:func:`parse_fov`).  The ranges are the schema's
    ``--spacing``, ``--min-separation`` and ``--fov`` fields.
    """

    spacing: float | None = None
    statistic: str | None = None
    separation: str | None = None
    min_separation: float | None = None
    fov: float | None = None
    lens: tuple[float, float] | None = None
    jump_mm: float | None = None

    def __post_init__(self):
        _set(self, "spacing", check_option("--spacing", self.spacing))
        _set(self, "jump_mm", check_option("--jump-mm", schema.default("--jump-mm") if self.jump_mm is None else self.jump_mm))
        statistic = schema.default("--statistic") if self.statistic is None else self.statistic
        _set(self, "statistic", check_option("--statistic", statistic))
        check_option("--separation", self.separation)
        _set(self, "min_separation", check_option("--min-separation", self.min_separation))
        _set_fov(self)

    def check_for(self, lab) -> None:
        """Refuse a spacing that would make more than :data:`MAX_CANDIDATES` candidates
        on ``lab``'s mountable surfaces (before anything is allocated)."""
        spacing = lab.mounting.spacing if self.spacing is None else self.spacing
        area = mountable_area(lab)
        n = area / spacing**2
        if n > MAX_CANDIDATES:
            flag = "--spacing" if self.spacing is not None else f"{lab.source or 'the lab'}: mounting.spacing"
            count = f"{n:,.0f}" if n < 1e9 else f"{n:.2g}"
            raise ConfigError(
                f"{flag}: {spacing:g} m would make about {count} candidate positions on {area:.0f} m² of mountable "
                f"surface; at most {MAX_CANDIDATES:,} allowed, expected a spacing of at least {math.sqrt(area / MAX_CANDIDATES):.3f} m"
            )

    def evaluate_kwargs(self) -> dict:
        """Keyword arguments of :func:`camplace.optimise.evaluate_layout`."""
        return {
            "spacing": self.spacing,
            "statistic": self.statistic,
            "separation": self.separation,
            "min_separation_deg": self.min_separation,
        }


@dataclass(frozen=True)
class SolveOptions:
    """The request to the optimiser (``--cameras``, ``--keep``, ``--solver``,
    ``--time-limit``, ``--alternatives``).

    ``cameras``: total number, kept ones included (>= 1); ``keep``: names or globs of lab
    cameras that stay; ``solver``: a cvxpy MILP solver (None: HiGHS); ``time_limit`` [s]
    > 0 (0 or None: none); ``alternatives``: next-best distinct layouts to report, 0 to
    :data:`MAX_ALTERNATIVES`.

    The coverage objective (``--objective``, ``--min-cameras``, ``--stride``,
    ``--margin``, ``--expected``, ``--perturb``): ``objective`` one of
    :func:`objectives` (None: the lab's ``separation.objective``); ``min_cameras`` >= 1
    (None: the lab's); ``stride`` frames >= 1; ``margin`` and ``expected`` weights >= 0
    and ``perturb`` the generalisation terms of :mod:`camplace.optimise.coverage`;
    ``robust``: minimise the worst single camera failure first
    (:mod:`camplace.optimise.failure`; coverage objective only); ``verbose``: let the MILP
    solver print its log (:func:`camplace.optimise.milp.solver_output`).
    """

    cameras: int
    keep: tuple[str, ...] = ()
    solver: str | None = None
    time_limit: float | None = None
    alternatives: int = schema.default("--alternatives")
    # the coverage objective (camplace.optimise.coverage); None: the lab's setting
    objective: str | None = None
    min_cameras: int | None = None
    stride: int = schema.default("--stride")
    margin: float = schema.default("--margin")
    expected: float = schema.default("--expected")
    perturb: bool = False
    # the worst single camera failure first (camplace.optimise.failure)
    robust: bool = False
    # the MILP solver's log on the console (camplace.optimise.milp.solver_output)
    verbose: bool = False

    def __post_init__(self):
        for flag in ("--cameras", "--alternatives", "--stride"):
            check_option(flag, getattr(self, flag[2:]))
        check_option("--objective", self.objective)
        check_option("--min-cameras", self.min_cameras)
        _set(self, "margin", check_option("--margin", self.margin))
        _set(self, "expected", check_option("--expected", self.expected))
        if not isinstance(self.perturb, bool):
            raise ConfigError(f"--perturb: {self.perturb!r} is not allowed; expected True or False")
        if not isinstance(self.robust, bool):
            raise ConfigError(f"--robust: {self.robust!r} is not allowed; expected True or False")
        if not isinstance(self.verbose, bool):
            raise ConfigError(f"--verbose: {self.verbose!r} is not allowed; expected True or False")
        _set(self, "keep", _globs(self.keep, "--keep"))
        limit = check_option("--time-limit", self.time_limit)
        _set(self, "time_limit", None if limit == 0 else limit)  # 0: no limit
        if self.solver is not None and not isinstance(self.solver, str):
            raise ConfigError(f"--solver: {self.solver!r} is not a solver name; expected e.g. HIGHS")


@dataclass(frozen=True)
class VisibilityOptions:
    """How ``compare`` predicts drop-out (``--marker``, ``--merge-margin-deg``,
    ``--merge-margin-px``, ``--resolution``, ``--fov``, ``--lost``); see
    :func:`camplace.visibility.visibility`.

    ``marker``: the marker the bar graph follows (None: the one lost most);
    ``merge_margin_deg`` [degrees] or ``merge_margin_px`` [pixels] with ``resolution``
    [pixels] and ``fov`` [degrees]; ``lost`` one of :data:`camplace.visibility.LOST_RULES`
    (None: the first, both).  ``fov`` is a circular cone as in :class:`ScoreOptions`;
    ``lens`` (or ``fov`` as two numbers) replaces the lab's ``camera.fov``; ``jump_mm``
    [mm] the threshold of a large predicted trajectory jump (None: 1 mm).
    """

    marker: str | None = None
    merge_margin_deg: float | None = None
    merge_margin_px: float | None = None
    resolution: float | None = None
    fov: float | None = None
    lost: str | None = None
    lens: tuple[float, float] | None = None
    jump_mm: float | None = None

    def __post_init__(self):
        _set(self, "lost", check_option("--lost", schema.default("--lost") if self.lost is None else self.lost))
        _set(self, "jump_mm", check_option("--jump-mm", schema.default("--jump-mm") if self.jump_mm is None else self.jump_mm))
        _set_fov(self)
        # the numbers fail here, before any mapping (visibility checks them again)
        for flag in ("--merge-margin-deg", "--merge-margin-px", "--resolution", "--fov"):
            check_option(flag, getattr(self, flag[2:].replace("-", "_")))
        if self.marker is not None and not isinstance(self.marker, str):
            raise ConfigError(f"--marker: {self.marker!r} is not a marker label; expected e.g. 'RHEE'")

    def visibility_kwargs(self) -> dict:
        """Keyword arguments of :func:`camplace.assess.compare.compare`."""
        return {
            "marker": self.marker,
            "merge_margin_deg": self.merge_margin_deg,
            "merge_margin_px": self.merge_margin_px,
            "resolution_px": self.resolution,
            "fov_deg": self.fov,
            "lost": self.lost,
            "jump_mm": self.jump_mm,
        }


def mountable_area(lab) -> float:
    """Area of the surfaces cameras may be mounted on [m²], within the height band: the
    lab's ``mounting.surfaces``, else the room's four walls."""
    from camplace.model import AXES, VOLUME_PREFIX, horizontal_axes

    k = AXES.index(lab.up)
    h = list(horizontal_axes(lab.up))
    names = tuple(lab.mounting.surfaces) or tuple(f"{AXES[a]}_{end}" for a in h for end in ("min", "max"))
    total = 0.0
    for name in names:
        box = lab.room
        if name.startswith(VOLUME_PREFIX):
            box, name = lab.volume, name[len(VOLUME_PREFIX) :]
        if box is None:
            continue
        size = box.size
        if name in ("floor", "ceiling"):
            total += float(size[h[0]] * size[h[1]])
            continue
        axis = AXES.index(name[0]) if name[:1] in AXES else -1
        if axis not in h:
            continue
        other = h[1] if axis == h[0] else h[0]
        height = float(size[k])
        if lab.mounting.height is not None:
            lo, hi = lab.mounting.height
            height = max(0.0, min(hi, height) - max(lo, 0.0))
        total += float(size[other]) * height
    return total
