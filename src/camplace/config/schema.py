"""The config schema: every key of a lab file, of a layout file and of the command line's
shared options, declared once.

Each :class:`Field` says a key's path, what kind of value it takes, its unit, its default,
its choices and a one-line description.  :mod:`camplace.config.validate` checks values
against these fields (the lab and layout readers, :mod:`camplace.io.lab` and
:mod:`camplace.io.layout`, and the command-line option classes);
:func:`~camplace.io.lab.dump_lab` walks them to write a lab; the
:class:`~camplace.model.Lab` defaults, the command line's types, defaults, choices and
help, and ``docs/config.md`` (held to the tables by a test) all read them here.

Key paths are written ``section.key``; the keys of list items are under ``list[]``
(``cameras[].position``).  Command-line options are keyed by their flag (``--scale``).

>>> default("grid.cell"), choices("separation.measure")
(0.01, ('azimuth', '3d'))
>>> keys("grid")
('cell', 'shadow_cell', 'max_cells')

This module is pure Python: no NumPy, no YAML.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace as dataclass_replace
from typing import Any

__all__ = [
    "Field",
    "REQUIRED",
    "LAB_FIELDS",
    "LAYOUT_FIELDS",
    "OPTION_FIELDS",
    "field",
    "default",
    "choices",
    "keys",
    "required",
    "is_required",
    "MAX_FILE_BYTES",
    "MAX_DEPTH",
    "WARN_CELLS",
    "BYTES_PER_CELL",
    "MAX_CANDIDATES",
    "BYTES_PER_CANDIDATE",
    "MAX_SOLVE_CANDIDATES",
    "MAX_ALTERNATIVES",
    "MAX_OBSTACLES",
    "MAX_SEGMENTS",
    "sections",
    "check_range",
    "DEFAULT_LENS",
    "NO_LENS",
]


class _Required:
    """The default of a key that must be given."""

    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a required key.
REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Field:
    """One key of a config file or one shared command-line option.

    Attributes
    ----------
    key : str
        Key path (``grid.cell``, ``cameras[].name``) or, for options, the flag (``--scale``).
    kind : str
        What it holds: ``section`` (a mapping of further keys), ``list`` (of mappings, whose
        keys are ``key[]...``), ``string``, ``choice``, ``bool``, ``length`` (a number in
        the file's length unit), ``number``, ``whole``, ``span`` (``[low, high]`` lengths),
        ``point`` (``[x, y, z]`` lengths), ``pair`` (``[a, b]`` lengths), ``labels`` (a list of
        marker labels), ``bounds`` (``[low, high]``, null ends open),
        ``frames``, ``globs``, ``glob-lengths``, ``glob-weights``, ``marker-segments`` (a
        mapping of marker label: segment name or ``none``), ``surface``,
        ``surfaces``, ``aim`` (a point, or ``{pan, tilt}`` angles), ``angles``
        (``[h, v]`` angles), ``pixels`` (``[a, b]`` pixel counts), or ``info`` (read back
        as information only).
    doc : str
        One line for people.
    default : object
        The value when the key is left out, as the model holds it (lengths in metres,
        tuples for lists); ``None`` = none; :data:`REQUIRED` = must be given.
    unit : str
        ``length`` (the file's unit, metres inside camplace), ``m``, ``degrees``,
        ``cells``, ``s``, ``pixels`` or ``""``.
    choices : tuple of str
        The values a ``choice`` takes, in the order messages list them.
    check : str
        The condition on a number: ``positive``, ``non-negative``, or an interval
        ``[lo, hi]`` with either end open (``[0, 180)``, ``(0, 360]``; ``(0, 180)`` for
        each angle of a pair); ``""`` = any finite value.
    attr : str
        Where a lab keeps it (:class:`~camplace.model.Lab` attribute, dotted for
        ``mounting.*``); ``""`` = not kept (``units``) or not a lab key.
    comment : str
        The comment :func:`~camplace.io.lab.dump_lab` writes after the value.
    missing : str
        The "expected" text of the error for a required key left out (``{u}`` = the
        length unit).
    noun : str
        Options: what a value is called in the option's error (``an angle`` in
        "expected an angle from 0 to 180 [degrees]"); ``""`` = by its kind.
    lab : str
        Options: the lab key whose setting applies when the option is not given.
    unset : str
        Options: what leaving the option out means, beyond its default or the lab's
        setting (``unlimited``; ``else this machine``), for the help.
    """

    key: str
    kind: str
    doc: str
    default: Any = None
    unit: str = ""
    choices: tuple = ()
    check: str = ""
    attr: str = ""
    comment: str = ""
    missing: str = ""
    noun: str = ""
    lab: str = ""
    unset: str = ""

    @property
    def name(self) -> str:
        """The last part of the key path (``cell`` for ``grid.cell``)."""
        return self.key.rsplit(".", 1)[-1]

    @property
    def parent(self) -> str:
        """The section the key is in (``""`` at the top, ``cameras[]`` for camera keys)."""
        return self.key.rsplit(".", 1)[0] if "." in self.key else ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


# ----------------------------------------------------------------------------- limits

#: Largest lab or layout file read [bytes]: lab files are a few kB.
MAX_FILE_BYTES = 10_000_000

#: Deepest nesting of mappings and lists in a lab or layout file (a lab needs 4).
MAX_DEPTH = 64

#: Above this many map cells (all mapped surfaces together) loading warns about memory.
WARN_CELLS = 50_000_000

#: Bytes per map cell at the peak of a map with the default layers: each layer's int64
#: counts and float64 occlusion and the composite's (80 bytes held, measured with
#: tracemalloc on the gait room), plus the kernels' own buffers (89 bytes of resident
#: memory a cell at 0.004 m); merges alone peak at 41.
BYTES_PER_CELL = 96

#: Most candidate camera positions built (before the height band and the zones).
MAX_CANDIDATES = 1_000_000

#: Bytes per candidate held while they are built: position, mounting point, height,
#: patch bounds, cost and sight line (about 20 numbers).
BYTES_PER_CANDIDATE = 160

#: Most candidate positions a solve takes on (mountable area / spacing squared, checked
#: before mapping): beyond it the MILP needs more memory and time than a workstation has.
MAX_SOLVE_CANDIDATES = 200_000

#: Most alternative layouts reported (each one is a further solve).
MAX_ALTERNATIVES = 20

#: Most rows a console list prints (``explain --top``).
MAX_LISTED = 10_000

#: Most obstacles a lab file declares: each one is a shadow per marker sample and a test
#: per candidate, and a lab has a handful.
MAX_OBSTACLES = 1000

#: The facing rule's default widening delta [degrees] (``body.facing_deg``): the value of
#: 0-50 with the highest median F1 over the 23 masked cameras of docs/validation.md
#: (with a field of view, and without one alike); chosen by the same rule on two trials,
#: it scores F1 0.73 on the other two (median of the six splits).
FACING_DEG = 10.0

#: Most body segments a lab file declares (a full-body template has about 15).
MAX_SEGMENTS = 200

#: No number in a lab or layout file is larger than this in size: checked as each is
#: read, before any arithmetic, so nothing downstream overflows.
MAX_NUMBER = 1e9

#: No coordinate or length in a lab or layout file is further than this from zero [m]:
#: no capture room is a kilometre across.
MAX_LENGTH_M = 1000.0

#: No angle in a lab or layout file (a camera's pan and roll) is larger than this in size
#: [degrees]: one full turn each way.
MAX_TURN_DEG = 360.0

#: Most cameras a lab, layout or calibration file holds: gait and sports labs use 6 to 40,
#: and 256 leaves room for the largest studios while bounding the work, since every
#: camera is one more visibility pass over every marker sample (about 60 ms on the bundled
#: example, seconds on a long trial) and the one-camera failure analysis repeats each.
MAX_CAMERAS = 256

#: The longest name, label, glob or address in a lab or layout file, and the longest
#: camera name in a calibration [characters]: names are shown in tables, pictures and
#: file names.
MAX_TEXT_CHARS = 256

_SIDES = "xyz"

#: The lab's default lens, ``camera.fov`` [degrees], (horizontal, vertical): a Vicon MX40+
#: camera with a 20 mm lens at 160 Hz, the worked example in chapter 3 (MX Cameras,
#: p. 3-7, below the AOV and FOV formulae of Table 3-2; Table 3-3 in the 2007 printing)
#: of Vicon's *Vicon MX Hardware System Reference* (2006 and 2007 printings):
#: 2 atan(16.5 / 40) = 44.8° by 2 atan(12.1 / 40) = 33.7°.  A camera has a lens by
#: default; ``camera: {fov: none}`` gives the paper's camera, which sees in every
#: direction.
DEFAULT_LENS: tuple[float, float] = (44.8, 33.7)

_DEFAULT_LENS_DOC = (
    "Full horizontal and vertical field of view [h, v] of each camera's sensor, by default "
    f"{DEFAULT_LENS[0]:g} x {DEFAULT_LENS[1]:g} (a Vicon MX40+ with a 20 mm lens); "
    "none (or null) = every direction, the paper's all-seeing camera."
)

#: ``camera.ray_error_px``: a marker's image-centre error [px].  A calibration reports
#: the RMS reprojection error of the wand's markers (Vicon's IMAGE_ERROR; the bundled
#: example, examples/calibration/gait-lab.xcp, is generated by camplace with 0.09-0.12
#: px); a marker on a moving subject, smaller and partly occluded, is centred less well,
#: so the default is about twice that.  An assumption, not a measurement: replace it by
#: your own system's figure (a calibration's per-camera IMAGE_ERROR is used where given).
RAY_ERROR_PX = 0.2
#: ``camera.resolution_px``: pixels across the default lens's horizontal field of view:
#: the width of a 4-megapixel MX40 sensor as commonly given (2352 x 1728 px), not checked
#: here against the sensor table of Vicon's MX Hardware reference; give your camera's.
RESOLUTION_PX = 2352.0

#: ``camera.fov`` for a camera without a lens (the paper's all-seeing camera), as lab
#: files write it; YAML's ``null`` reads the same.
NO_LENS = "none"


def _box(prefix: str, what: str) -> tuple[Field, ...]:
    return tuple(
        Field(
            f"{prefix}.{a}",
            "span",
            f"Extent of the {what} along {a}, low < high.",
            default=REQUIRED,
            unit="length",
            missing="[low, high] {u}",
        )
        for a in _SIDES
    )


# ----------------------------------------------------------------------------- lab files


def _LENS(prefix: str, whose: str, unset: str = "the lab's (camera.fov)") -> tuple[Field, ...]:
    """The field of view and range keys of a camera entry and of the lab-wide ``camera:``
    (``unset``: what a null field of view means)."""
    return (
        Field(
            f"{prefix}.fov",
            "angles",
            f"Full horizontal and vertical field of view [h, v] of {whose} sensor; null = {unset}.",
            default=None,
            unit="degrees",
            check="(0, 180)",
        ),
        Field(
            f"{prefix}.focal_px",
            "pixels",
            "Instead of fov: the focal lengths [fx, fy] in pixels, with sensor_px.",
            default=None,
            check="positive",
        ),
        Field(
            f"{prefix}.sensor_px",
            "pixels",
            "With focal_px: the sensor's width and height [w, h] in pixels.",
            default=None,
            check="positive",
        ),
        Field(
            f"{prefix}.max_range",
            "length",
            "Farthest distance at which a marker is seen; null = no limit.",
            default=None,
            unit="length",
            check="positive",
        ),
    )


_CAMERA = (
    Field(
        "cameras[].name",
        "string",
        "Unique name: `camplace solve --keep cam1,cam2` names cameras by it; whole numbers are taken as names.",
        default=REQUIRED,
        missing="a name for the camera, e.g. name: cam1",
    ),
    Field(
        "cameras[].position",
        "point",
        "Camera centre, inside the room.",
        default=REQUIRED,
        unit="length",
        missing="the camera centre, position: [x, y, z] {u}",
    ),
    Field("cameras[].surface", "surface", "The surface it is mounted on ('' = free-standing).", default=""),
    Field("cameras[].keep", "bool", "The camera stays where it is when solving.", default=False),
    Field(
        "cameras[].aim",
        "aim",
        "Where the optical axis points: a point [x, y, z], or {pan, tilt} [degrees] in the report's convention; null = the target.",
        default=None,
        unit="length",
    ),
    Field(
        "cameras[].roll",
        "number",
        "Turn about the optical axis; 0 = image rows parallel to the floor, positive = clockwise seen from behind the camera.",
        default=0.0,
        unit="degrees",
    ),
    *_LENS("cameras[]", "the camera's"),
    Field(
        "cameras[].residual_mm",
        "number",
        "The calibration's 3-D residual [mm], shown in reports; null = none.",
        default=None,
        check="non-negative",
    ),
    Field(
        "cameras[].ray_error_deg",
        "number",
        "The angular error of the camera's rays [degrees] (from a Vicon calibration's IMAGE_ERROR), "
        "for the predicted trajectory jumps; null = the lab's (camera.ray_error_px).",
        default=None,
        check="non-negative",
    ),
)

LAB_FIELDS: tuple[Field, ...] = (
    Field("name", "string", "A label for the lab, shown in reports.", default="", attr="name"),
    Field("units", "choice", "Unit of every length in this file.", default="m", choices=("mm", "cm", "m")),
    Field(
        "up",
        "choice",
        "The vertical axis of the data: it decides the floor, the ceiling and the wall names.",
        default="z",
        choices=("x", "y", "z"),
        attr="up",
        comment="vertical axis of the data",
    ),
    Field(
        "room",
        "section",
        "The laboratory volume, wall to wall and floor to ceiling, in the C3D's coordinates.",
        default=REQUIRED,
        missing="the laboratory volume, a mapping with x, y, z: [low, high] {u}",
        comment="the laboratory volume [m], in the C3D's coordinates",
    ),
    *_box("room", "room"),
    Field(
        "volume",
        "section",
        "The motion-capture volume, inside the room; null = none.",
        default=None,
        comment="the motion-capture volume [m]",
    ),
    *_box("volume", "capture volume"),
    Field(
        "volume.map",
        "bool",
        "Also map the capture volume's six surfaces.",
        default=False,
        attr="map_volume",
        comment="also map the capture volume's surfaces",
    ),
    Field("grid", "section", "The map grid.", default={}),
    Field(
        "grid.cell",
        "length",
        "Side of the square map cells.",
        default=0.01,
        unit="length",
        check="positive",
        attr="cell",
        comment="map cell side [m]",
    ),
    Field(
        "grid.shadow_cell",
        "length",
        "Side of the cells the body, facing and obstacle layers are counted on, exactly at their centres: a whole number "
        "of map cells (rounded to one; the map cell when smaller), each map cell taking its shadow cell's count.  The "
        "merges layer is always counted on the map cell; grid.shadow_cell equal to grid.cell counts every layer there.",
        default=0.05,
        unit="length",
        check="positive",
        attr="shadow_cell",
        comment="cell of the body, facing and obstacle layers [m]: shadows are wide, a candidate averages its patch",
    ),
    Field(
        "grid.max_cells",
        "whole",
        "Most map cells (all mapped surfaces together) camplace allocates; raise it only on a machine with the memory.",
        default=500_000_000,
        unit="cells",
        check="positive",
        attr="max_cells",
        comment=f"refuse grids above this many cells ({BYTES_PER_CELL} bytes each)",
    ),
    Field("markers", "section", "The markers.", default={}),
    Field(
        "markers.radius",
        "length",
        "Marker radius (not diameter), for every marker without an override.",
        default=0.007,
        unit="length",
        check="positive",
        attr="marker_radius",
        comment="[m]",
    ),
    Field(
        "markers.radius_overrides",
        "glob-lengths",
        "Per-marker radii: label glob: radius; the first match wins.",
        default=(),
        unit="length",
        check="positive",
        attr="radius_overrides",
        comment="label glob: radius [m], first match wins",
    ),
    Field(
        "markers.include",
        "globs",
        "Use only the markers that match one of these label globs ([] = every real marker).",
        default=(),
        attr="include",
        comment="label globs; [] = every real marker",
    ),
    Field(
        "markers.exclude",
        "globs",
        "Leave out the markers that match one of these label globs.",
        default=(),
        attr="exclude",
        comment="label globs left out",
    ),
    Field(
        "markers.zero_is_gap",
        "bool",
        "Treat samples at exactly (0, 0, 0) as gaps.",
        default=True,
        attr="zero_is_gap",
        comment="samples at exactly (0, 0, 0) are gaps",
    ),
    Field(
        "frames",
        "frames",
        "Frames of every trial to use: 'START:STOP:STEP' (Python slice) or a mapping; null = every frame.",
        default=None,
        attr="frames",
    ),
    Field("frames.start", "whole", "First frame (0 = the first stored; negative counts from the end).", default=None),
    Field("frames.stop", "whole", "Frame after the last one used.", default=None),
    Field("frames.step", "whole", "Use every STEP-th frame.", default=None, check="positive"),
    Field(
        "mounting",
        "section",
        "Where cameras can be mounted: the candidates the optimiser chooses from.",
        default={},
        comment="where cameras can go",
    ),
    Field(
        "mounting.surfaces",
        "surfaces",
        "Room surfaces that take cameras, each once; `walls` = the four walls; [] = every wall.",
        default=(),
        attr="mounting.surfaces",
    ),
    Field(
        "mounting.height",
        "span",
        "Band above the floor where cameras can go, inside [0, room height]; null = the whole surface.",
        default=None,
        unit="length",
        attr="mounting.height",
    ),
    Field(
        "mounting.tiers",
        "list",
        "Height tiers for many cameras: a list of [low, high] bands above the floor on "
        "the walls, and `ceiling` for the ceiling (a truss) as a tier of its own; used when cameras x "
        "separation.min_deg > 360 (docs/many-cameras.md); [] = no tiers.",
        default=(),
        unit="length",
        attr="mounting.tiers",
        comment="[low, high] bands above the floor [m], or ceiling",
    ),
    Field(
        "mounting.spacing",
        "length",
        "Spacing of the candidate grid on the mountable surfaces.",
        default=0.1,
        unit="length",
        check="positive",
        attr="mounting.spacing",
        comment="candidate grid [m]",
    ),
    Field(
        "mounting.setback",
        "length",
        "How far in front of the surface the camera centre sits.",
        default=0.0,
        unit="length",
        check="non-negative",
        attr="mounting.setback",
        comment="camera centre in front of the surface [m]",
    ),
    Field("mounting.exclude", "list", "Zones without cameras: doors, windows, a one-way mirror.", default=(), attr="mounting.exclude"),
    Field(
        "mounting.exclude[].name",
        "string",
        "Shown in reports and messages.",
        default=REQUIRED,
        missing="a name for the zone, e.g. name: door",
    ),
    Field("mounting.exclude[].surface", "surface", "Restrict the zone to one surface ('' = any surface).", default=""),
    *(
        Field(f"mounting.exclude[].{a}", "bounds", f"The zone's bounds along {a}; null (or left out) = open.", default=None, unit="length")
        for a in _SIDES
    ),
    Field(
        "camera",
        "section",
        "The default camera model: candidates and every camera without its own use it.",
        default={},
        comment="default camera model: candidates and cameras without their own",
    ),
    *(
        dataclass_replace(
            f,
            attr={"fov": "camera.fov_deg", "max_range": "camera.max_range"}.get(f.name, ""),
            comment="[m]" if f.name == "max_range" else "",
            default=DEFAULT_LENS if f.name == "fov" else f.default,
            doc=_DEFAULT_LENS_DOC if f.name == "fov" else f.doc,
        )
        for f in _LENS("camera", "each camera's")
    ),
    Field(
        "camera.ray_error_px",
        "number",
        "The error of a marker's image centre [px] (the RMS of the 2-D error, both image axes together) "
        "of every camera without its own (cameras[].ray_error_deg): what the predicted "
        "trajectory jumps at each camera drop-in and drop-out follow from.",
        default=RAY_ERROR_PX,
        check="positive",
        attr="camera.ray_error_px",
        comment="a marker's image-centre error [px]",
    ),
    Field(
        "camera.resolution_px",
        "number",
        "Pixels across the horizontal field of view: with it, ray_error_px becomes an angle.",
        default=RESOLUTION_PX,
        check="positive",
        attr="camera.resolution_px",
        comment="pixels across the horizontal field of view",
    ),
    Field("cameras", "list", "The cameras the lab has now.", default=(), attr="cameras"),
    *_CAMERA,
    Field(
        "target",
        "point",
        "The point cameras aim at, inside the room; null = the capture-volume centre "
        "(without a volume: the room's centre 1 m above the floor).",
        default=None,
        unit="length",
        attr="target",
    ),
    Field("separation", "section", "How far apart cameras must be.", default={}),
    Field(
        "separation.min_deg",
        "number",
        "Least angle between adjacent cameras' lines of sight to the target; 0 turns the constraint off.",
        default=45.0,
        unit="degrees",
        check="[0, 180)",
        attr="min_separation_deg",
        comment="between adjacent cameras [degrees]",
    ),
    Field(
        "separation.measure",
        "choice",
        "How that angle is measured: azimuth (around the target, on the floor) or 3d (between the lines of sight).",
        default="azimuth",
        choices=("azimuth", "3d"),
        attr="separation",
    ),
    Field(
        "separation.min_sight_deg",
        "number",
        "With height tiers (mounting.tiers): least 3-D angle between any two cameras' lines of sight to the target, whatever their tiers.",
        default=15.0,
        unit="degrees",
        check="[0, 180)",
        attr="min_sight_deg",
        comment="between any two lines of sight, with tiers [degrees]",
    ),
    Field(
        "separation.objective",
        "choice",
        "summed-occlusion (the paper's: each camera's occlusion on its own) or "
        "coverage (the fewest marker-frames seen by fewer than separation.min_cameras cameras).",
        default="summed-occlusion",
        choices=("summed-occlusion", "coverage"),
        attr="objective",
        comment="summed-occlusion | coverage",
    ),
    Field(
        "separation.min_cameras",
        "whole",
        "Cameras a marker needs to be reconstructed (the coverage objective).",
        default=2,
        check="positive",
        attr="min_cameras",
        comment="cameras that must see a marker",
    ),
    Field("trials", "section", "How several trials combine into one composite map.", default={}),
    Field(
        "trials.weights",
        "glob-weights",
        "Weight of each trial's counts: trial-name glob: weight >= 0; the first match wins, unmatched trials weigh 1.",
        default=(),
        check="non-negative",
        attr="trial_weights",
        comment="trial-name glob: weight, first match wins",
    ),
    Field(
        "trials.normalise",
        "bool",
        "Divide each trial's counts by its frame count.",
        default=False,
        attr="normalise",
        comment="divide each trial by its frame count",
    ),
    Field(
        "body",
        "section",
        "The subject's body as occluder: a template's segments and your own.",
        default={},
        comment="the subject's body as occluder",
    ),
    Field(
        "body.template",
        "string",
        "Which built-in segments: auto (for the marker set recognised in each trial), "
        "none (no body: merges only, the paper's method) or a built-in template's name.",
        default="auto",
        attr="body.template",
        comment="auto | none | a built-in template's name",
    ),
    Field(
        "body.facing_deg",
        "number",
        "The facing rule: a marker on the skin is not seen by a camera whose direction from the marker makes more than "
        "90 degrees + this angle with the skin's outward normal there (docs/body.md); 0 = its tangent plane, "
        "a negative value turns the rule off.",
        default=FACING_DEG,
        unit="degrees",
        check="[-180, 90)",
        attr="body.facing_deg",
        comment="skin facing rule: 90 + this [degrees]; negative = off",
    ),
    Field(
        "body.hosts",
        "marker-segments",
        "The segment a marker sits on, overriding the one camplace assigns (the nearest), or none "
        "(a marker on a wand, a plate or an obstacle that the skin does not hide).",
        default=(),
        attr="body.hosts",
        comment="marker: segment name or none",
    ),
    Field(
        "body.segments", "list", "Segments added to the template's, or replacing one of the same name.", default=(), attr="body.segments"
    ),
    Field(
        "body.segments[].name",
        "string",
        "Unique name; a template segment of the same name is replaced.",
        default=REQUIRED,
        missing="a name for the segment, e.g. name: left shank",
    ),
    Field(
        "body.segments[].from",
        "labels",
        "Marker labels whose mean in each frame is one end of the segment's axis.",
        default=REQUIRED,
        missing="the labels placing one end, e.g. from: [LKNE]",
    ),
    Field(
        "body.segments[].to",
        "labels",
        "Marker labels whose mean in each frame is the other end.",
        default=REQUIRED,
        missing="the labels placing the other end, e.g. to: [LANK]",
    ),
    Field(
        "body.segments[].radius",
        "length",
        "Radius of the capsule around the axis.",
        default=REQUIRED,
        unit="length",
        check="positive",
        missing="the segment's radius, e.g. radius: 0.05 {u}",
    ),
    Field(
        "obstacles",
        "list",
        "Static obstacles (stairs, parallel bars, a treadmill's frame, a pillar), in lab coordinates.",
        default=(),
        attr="obstacles",
    ),
    Field(
        "obstacles[].name",
        "string",
        "Unique name, shown in warnings and pictures.",
        default=REQUIRED,
        missing="a name for the obstacle, e.g. name: stairs",
    ),
    Field("obstacles[].box", "section", "An axis-aligned box; give exactly one of box and cylinder.", default=None),
    *_box("obstacles[].box", "box"),
    Field("obstacles[].cylinder", "section", "A vertical cylinder; give exactly one of box and cylinder.", default=None),
    Field(
        "obstacles[].cylinder.centre",
        "pair",
        "Where its axis stands: the two horizontal coordinates in alphabetical order ([x, y] for Z up, [x, z] for Y up, [y, z] for X up).",
        default=REQUIRED,
        unit="length",
        missing="[a, b] {u}, the two horizontal coordinates of its axis",
    ),
    Field(
        "obstacles[].cylinder.radius",
        "length",
        "Its radius.",
        default=REQUIRED,
        unit="length",
        check="positive",
        missing="the cylinder's radius {u}",
    ),
    *(
        Field(
            f"obstacles[].cylinder.{a}",
            "span",
            f"Its extent along the up axis, low < high: the key is the up "
            f"axis's name ({a} in a {a.upper()}-up lab; required there, not allowed otherwise).",
            default=None,
            unit="length",
        )
        for a in _SIDES
    ),
    Field(
        "scheduler",
        "string",
        "Address of a Dask scheduler (tcp://host:8786) that maps the trials on its "
        'cluster (`pip install "camplace[dask]"`); null = on this machine; --scheduler overrides it.',
        default=None,
        attr="scheduler",
        comment="a Dask scheduler's address; null = map on this machine",
    ),
    Field(
        "scheduler_timeout",
        "number",
        "Seconds the Dask scheduler has to take the connection and answer before the command "
        "stops with an error; --scheduler-timeout overrides it.",
        default=10.0,
        unit="s",
        check="(0, 3600]",
        attr="scheduler_timeout",
        comment="seconds the scheduler has to answer",
    ),
)

# ----------------------------------------------------------------------------- layout files

_CAMERA_INFO = (
    "height_m",
    "azimuth_deg",
    "elevation_deg",
    "pan_deg",
    "tilt_deg",
    "pan_from_wall_deg",
    "corner",
    "from_corner_m",
    "from_walls_m",
    "offset_m",
    "distance_to_target_m",
    "score",
    "percentile",
    "neighbours",
    "install",
)

LAYOUT_FIELDS: tuple[Field, ...] = (
    Field("layout", "string", "The layout's name (default: the file name without .yaml).", default=""),
    Field("target", "point", "The point the cameras aim at [m]; null = the lab's.", default=None, unit="m"),
    Field("cameras", "list", "The cameras of the layout.", default=REQUIRED, missing="a list of cameras, each with name and position"),
    *(
        dataclass_replace(f, unit="m")
        if f.unit == "length" and f.key != "cameras[].position"
        else f
        if f.key != "cameras[].position"
        else Field(
            f.key, f.kind, "Camera centre [m], inside the lab's room when a lab is given.", default=REQUIRED, unit="m", missing=f.missing
        )
        for f in _CAMERA
    ),
    *(Field(f"cameras[].{k}", "info", "Written by camplace for people; read back as information only.") for k in _CAMERA_INFO),
    Field("solver", "info", "The solver's status, objective, gap and time (information only)."),
    Field("alternatives", "info", "The next best layouts (information only)."),
    Field("inputs", "info", "The inputs the layout was made from (information only)."),
)

# ----------------------------------------------------------------------------- command line

OPTION_FIELDS: tuple[Field, ...] = (
    Field("--scale", "choice", "gray scale of the picture, linear as in the paper", default="linear", choices=("linear", "sqrt", "log")),
    Field("--statistic", "choice", "candidate cost over its map patch", default="mean", choices=("mean", "max", "mean+max")),
    Field(
        "--lost", "choice", "markers lost when two merge (far: only the farther one, optimistic)", default="both", choices=("both", "far")
    ),
    Field("--separation", "choice", "how separation is measured", default=None, choices=("azimuth", "3d"), lab="separation.measure"),
    Field(
        "--min-separation",
        "number",
        "minimum angle between adjacent cameras",
        default=None,
        unit="degrees",
        check="[0, 180]",
        noun="an angle",
        lab="separation.min_deg",
    ),
    Field(
        "--spacing",
        "length",
        "candidate grid spacing",
        default=None,
        unit="m",
        check="positive",
        noun="a candidate spacing",
        lab="mounting.spacing",
    ),
    Field("--alternatives", "whole", "also report the N next best distinct layouts", default=3, check=f"[0, {MAX_ALTERNATIVES}]"),
    Field("--top", "whole", "markers listed (--json lists all)", default=10, check=f"[0, {MAX_LISTED}]"),
    Field(
        "--cameras",
        "whole",
        "total number of cameras, kept ones included",
        default=REQUIRED,
        check="positive",
        missing="the number of cameras, e.g. --cameras 8",
    ),
    Field(
        "--time-limit",
        "number",
        "solver time budget: the best layout found by then, with its gap (status time_limit); 0: none",
        default=600.0,
        unit="s",
        check="non-negative",
        noun="a time",
    ),
    Field(
        "--fov",
        "number",
        "cameras' field of view [degrees], aimed at the target: H,V a lens as the lab's camera.fov (horizontal, vertical, "
        "each below 180) in place of the lab's, or DEG a circular cone of that full angle in place of the default lens",
        default=None,
        unit="degrees",
        check="(0, 360]",
        noun="an angle",
        unset="the lab's camera.fov",
    ),
    Field(
        "--merge-margin-deg", "number", "blobs closer than this also merge", default=0.0, unit="degrees", check="[0, 90)", noun="an angle"
    ),
    Field(
        "--merge-margin-px",
        "number",
        "the merge margin in pixels (needs --resolution and --fov)",
        default=None,
        unit="pixels",
        check="non-negative",
        noun="a margin",
    ),
    Field(
        "--resolution",
        "number",
        "camera image width across its field of view [pixels]",
        default=None,
        check="positive",
        noun="a number of pixels",
    ),
    Field(
        "--jump-mm",
        "number",
        "a predicted trajectory jump larger than this at a camera drop-in or drop-out is counted as large [mm]",
        default=1.0,
        check="positive",
        noun="a number of millimetres",
    ),
    Field(
        "--objective",
        "choice",
        "what the solve optimises",
        default=None,
        choices=("summed-occlusion", "coverage"),
        lab="separation.objective",
    ),
    Field("--min-cameras", "whole", "coverage: cameras a marker needs", default=None, check="positive", lab="separation.min_cameras"),
    Field(
        "--stride",
        "whole",
        "coverage: solve on every S-th frame; the figures on all frames are computed after",
        default=1,
        check="positive",
    ),
    Field("--margin", "number", "coverage: weight of marker-frames below N+1 cameras", default=0.0, check="non-negative", noun="a weight"),
    Field(
        "--expected",
        "number",
        "coverage: weight of the expected cameras losing each marker-frame",
        default=0.0,
        check="non-negative",
        noun="a weight",
    ),
    Field(
        "--jobs",
        "whole",
        "trials mapped at once, each in a process of its own",
        default=None,
        check="positive",
        unset="every core when the trials are big enough to gain from it, else 1",
    ),
    Field(
        "--scheduler",
        "string",
        "map the trials on a Dask cluster: its scheduler's address, e.g. tcp://10.0.0.5:8786",
        default=None,
        lab="scheduler",
        unset='else this machine; needs pip install "camplace[dask]"',
    ),
    Field(
        "--scheduler-timeout",
        "number",
        "time the Dask scheduler has to take the connection and answer",
        default=None,
        unit="s",
        check="(0, 3600]",
        noun="a time",
        lab="scheduler_timeout",
    ),
)

_TABLES = {"lab": LAB_FIELDS, "layout": LAYOUT_FIELDS, "option": OPTION_FIELDS}
_INDEX = {name: {f.key: f for f in table} for name, table in _TABLES.items()}


def _table_of(key: str, file: str | None) -> dict[str, Field]:
    if file is not None:
        return _INDEX[file]
    return _INDEX["option"] if key.startswith("-") else _INDEX["lab"]


def field(key: str, file: str | None = None) -> Field:
    """The field with this key path (``file``: ``lab`` (default), ``layout`` or ``option``;
    keys starting with ``-`` are options)."""
    try:
        return _table_of(key, file)[key]
    except KeyError:
        raise KeyError(f"{key!r} is not a key of the {file or 'lab'} schema") from None


def default(key: str, file: str | None = None) -> Any:
    """The default of a key (lengths in metres).

    >>> default("markers.radius"), default("mounting.spacing"), default("--lost")
    (0.007, 0.1, 'both')
    """
    value = field(key, file).default
    if value is REQUIRED:
        raise KeyError(f"{key!r} is required: it has no default")
    return value


def choices(key: str, file: str | None = None) -> tuple[str, ...]:
    """The values a choice key takes.

    >>> choices("--statistic")
    ('mean', 'max', 'mean+max')
    """
    f = field(key, file)
    if not f.choices:
        raise KeyError(f"{key!r} is not a choice")
    return f.choices


def keys(section: str, file: str = "lab") -> tuple[str, ...]:
    """The keys a section accepts, in the order of the table (``""`` = the top level,
    ``cameras[]`` = a camera entry)."""
    return tuple(f.name for f in _TABLES[file] if f.parent == section and not f.key.startswith("-"))


def sections(file: str = "lab") -> tuple[str, ...]:
    """Every section that has keys: ``""``, ``room``, ..., ``cameras[]``."""
    seen: dict[str, None] = {}
    for f in _TABLES[file]:
        if not f.key.startswith("-"):
            seen.setdefault(f.parent, None)
    return tuple(seen)


def required(section: str, file: str = "lab") -> tuple[str, ...]:
    """The keys of a section that must be given."""
    return tuple(f.name for f in _TABLES[file] if f.parent == section and f.required)


def is_required(key: str, file: str | None = None) -> bool:
    return field(key, file).required


def check_range(check: str) -> tuple[float, float, bool, bool] | None:
    """An interval check (``[0, 180)``) as (low, high, low included, high included);
    None for ``positive``, ``non-negative`` and ``""``.

    >>> check_range("[0, 180)"), check_range("positive")
    ((0.0, 180.0, True, False), None)
    """
    if not (check[:1] in "[(" and check[-1:] in "])" and "," in check):
        return None
    lo, hi = (float(x) for x in check[1:-1].split(","))
    return lo, hi, check[0] == "[", check[-1] == "]"
