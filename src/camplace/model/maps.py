"""Occlusion maps: counts per surface cell, layer by layer (merges, body, facing, obstacles)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import InitVar, dataclass

import numpy as np

from camplace.errors import ConfigError
from camplace.model.arrays import ArrayEq, frozen_array
from camplace.model.geometry import Box, Surface

#: The layers a map can count: the merges (the paper's cones), the body segments'
#: shadows, the facing rule (a camera behind the skin a marker sits on) and the
#: obstacles' shadows.
LAYERS = ("merges", "body", "facing", "obstacles")


def check_layers(layers, what: str = "--layers") -> tuple[str, ...]:
    """Layer names as given (a comma-separated string or a sequence) -> a tuple in
    :data:`LAYERS` order; a one-line :class:`ConfigError` for an unknown or empty one."""
    if isinstance(layers, str):
        layers = layers.split(",")
    try:
        items = [str(x).strip() for x in layers]
    except TypeError:
        raise ConfigError(f"{what}: {layers!r} is not a list of layers; expected some of {', '.join(LAYERS)}") from None
    items = [x for x in items if x]
    for x in items:
        if x not in LAYERS:
            raise ConfigError(f"{what}: {x!r} is not a layer; expected some of {', '.join(LAYERS)} (comma-separated)")
    if not items:
        raise ConfigError(f"{what}: no layer given; expected some of {', '.join(LAYERS)} (comma-separated)")
    return tuple(k for k in LAYERS if k in items)


@dataclass(frozen=True, eq=False)
class SurfaceMap(ArrayEq):
    """Occlusion on one surface, layer by layer.

    Attributes
    ----------
    surface : Surface
    counts : (rows, cols) ndarray of int64
        Events at each cell centre, summed over the counted layers (see
        :attr:`OcclusionMap.layers`) and over all trials: what is drawn and optimised.
        With the ``merges`` layer alone, the number of cones whose nappe contains the
        cell centre (the paper's map).
    occlusion : (rows, cols) ndarray of float64
        The weighted composite of the counted layers: ``sum_t w_t * counts_t`` (divided
        by each trial's frame count when normalised).  Equal to ``counts`` by default.
    layers : mapping of str to (rows, cols) ndarray of int64
        The events of each kind of :data:`LAYERS` that was computed (``merges``,
        ``body``, ``facing``, ``obstacles``); default ``{"merges": counts}`` (a map of the paper's
        method).  May hold more layers than are counted.
    layer_occlusion : mapping of str to (rows, cols) ndarray of float64
        The weighted composite of each layer; default the layers themselves when
        ``layers`` is given, ``{"merges": occlusion}`` otherwise.

    ``copy=False`` (not a field): the arrays given are the caller's to hand over (freshly
    made, written by nothing else): the map holds read-only views of them, not copies.
    """

    surface: Surface
    counts: np.ndarray
    occlusion: np.ndarray
    layers: Mapping[str, np.ndarray] | None = None
    layer_occlusion: Mapping[str, np.ndarray] | None = None
    copy: InitVar[bool] = True

    def __post_init__(self, copy: bool = True):
        shape = self.surface.shape
        object.__setattr__(self, "counts", frozen_array(self.counts, dtype=np.int64, shape=shape, copy=copy))
        object.__setattr__(self, "occlusion", frozen_array(self.occlusion, dtype=np.float64, shape=shape, copy=copy))
        layers, occ = self.layers, self.layer_occlusion
        if layers is None:
            layers = {"merges": self.counts}
            occ = {"merges": self.occlusion} if occ is None else occ
        elif occ is None:
            occ = layers
        if set(layers) - set(LAYERS):
            raise ValueError(f"unknown layers {sorted(set(layers) - set(LAYERS))}; expected some of {LAYERS}")
        if set(occ) != set(layers):
            raise ValueError(f"layer_occlusion has layers {sorted(occ)}, layers has {sorted(layers)}; expected the same")
        order = [k for k in LAYERS if k in layers]
        object.__setattr__(self, "layers", {k: frozen_array(layers[k], dtype=np.int64, shape=shape, copy=copy) for k in order})
        object.__setattr__(self, "layer_occlusion", {k: frozen_array(occ[k], dtype=np.float64, shape=shape, copy=copy) for k in order})

    @classmethod
    def from_layers(
        cls, surface: Surface, layers: Mapping[str, np.ndarray], layer_occlusion=None, counted=None, *, copy: bool = True
    ) -> SurfaceMap:
        """A surface map whose ``counts`` and ``occlusion`` are the sums of the
        ``counted`` layers (default: all of ``layers``).

        ``copy=False``: the arrays given are handed over (freshly made, or read-only
        and owned by another map): the map holds views of them, and with one counted
        layer its ``counts`` and ``occlusion`` are that layer's arrays."""
        counted = tuple(layers) if counted is None else tuple(counted)
        occ = layers if layer_occlusion is None else layer_occlusion
        missing = [k for k in counted if k not in layers]
        if missing:
            raise KeyError(missing[0])
        if not copy and len(counted) == 1:
            counts = np.asarray(layers[counted[0]], dtype=np.int64)
            total = np.asarray(occ[counted[0]], dtype=np.float64)
        else:
            counts = np.zeros(surface.shape, dtype=np.int64)
            total = np.zeros(surface.shape, dtype=np.float64)
            for k in counted:
                counts += np.asarray(layers[k], dtype=np.int64)
                total += np.asarray(occ[k], dtype=np.float64)
        # counts and total are made here (or handed over): never copied again
        return cls(surface, counts, total, layers, occ, copy=False) if not copy else cls._made(surface, counts, total, layers, occ)

    @classmethod
    def _made(cls, surface, counts, total, layers, occ) -> SurfaceMap:
        """The map of ``counts`` and ``total`` made by :meth:`from_layers` (held as they
        are) and of copies of the caller's ``layers`` and ``occ``."""
        shape = surface.shape
        layers = {k: frozen_array(a, dtype=np.int64, shape=shape) for k, a in layers.items()}
        occ = {k: frozen_array(a, dtype=np.float64, shape=shape) for k, a in occ.items()} if occ is not layers else None
        return cls(surface, counts, total, layers, layers if occ is None else occ, copy=False)

    @property
    def name(self) -> str:
        return self.surface.name

    def cell_centres(self) -> np.ndarray:
        return self.surface.cell_centres()


@dataclass(frozen=True, eq=False)
class OcclusionMap(ArrayEq):
    """Occlusion maps of a lab's surfaces, with what made them.

    ``surfaces`` maps each surface name to its :class:`SurfaceMap`, in drawing order.
    ``trials`` holds (name, source, n_frames, weight) of each trial used.
    ``path`` is the movement's centroid path [m] (n, 3), for drawing the walking
    direction, or None.  ``layers`` names the layers summed into each surface's
    ``counts`` and ``occlusion`` (default: every layer the surfaces hold; a map of the
    paper's method counts ``("merges",)``).  ``body`` is the body template of each trial
    ('' where it got no segments), ``notes`` what the user should be told about how the
    map was made (the template chosen, segments that could not be formed).
    """

    surfaces: Mapping[str, SurfaceMap]
    trials: tuple[tuple[str, str, int, float], ...]
    marker_radius: float
    n_cones: int
    normalised: bool = False
    up: str = "z"
    room: Box | None = None
    volume: Box | None = None
    version: str = ""
    path: np.ndarray | None = None
    layers: tuple[str, ...] | None = None
    body: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "surfaces", dict(self.surfaces))
        if self.path is not None:
            object.__setattr__(self, "path", frozen_array(self.path).reshape(-1, 3))
        object.__setattr__(self, "body", tuple(self.body))
        object.__setattr__(self, "notes", tuple(self.notes))
        held = self.held_layers
        layers = held if self.layers is None else tuple(k for k in LAYERS if k in tuple(self.layers))
        if self.layers is not None and len(layers) != len(set(self.layers)):
            raise ValueError(f"unknown layers in {tuple(self.layers)}; expected some of {LAYERS}")
        for name, smap in self.surfaces.items():
            missing = [k for k in layers if k not in smap.layers]
            if missing:
                raise ValueError(f"surface {name!r} has no {missing[0]!r} layer; it holds {', '.join(smap.layers)}")
        object.__setattr__(self, "layers", layers)

    def __getitem__(self, name: str) -> SurfaceMap:
        return self.surfaces[name]

    def __iter__(self):
        return iter(self.surfaces.values())

    @property
    def max_occlusion(self) -> float:
        return max((float(s.occlusion.max()) for s in self.surfaces.values()), default=0.0)

    @property
    def held_layers(self) -> tuple[str, ...]:
        """The layers every surface holds (computed, counted or not), in :data:`LAYERS` order."""
        held = [set(s.layers or ()) for s in self.surfaces.values()]
        common = set.intersection(*held) if held else {"merges"}
        return tuple(k for k in LAYERS if k in common)

    def with_layers(self, layers=None, what: str = "--layers") -> OcclusionMap:
        """The same map counting only ``layers`` (names or a comma-separated string;
        None: every layer it holds): ``counts`` and ``occlusion`` re-summed.

        Raises :class:`ConfigError` (naming ``what``) for an unknown layer or one the
        map was not made with.
        """
        from dataclasses import replace

        wanted = self.held_layers if layers is None else check_layers(layers, what)
        missing = [k for k in wanted if k not in self.held_layers]
        if missing:
            raise ConfigError(
                f"{what}: the map has no {missing[0]!r} layer (it holds {', '.join(self.held_layers)}); "
                "expected one of those, or a map made with that layer"
            )
        if wanted == self.layers:
            return self
        surfaces = {
            # the layers are this map's read-only arrays: shared, not copied
            name: SurfaceMap.from_layers(s.surface, s.layers or {}, s.layer_occlusion, counted=wanted, copy=False)
            for name, s in self.surfaces.items()
        }
        return replace(self, surfaces=surfaces, layers=wanted)


# ----------------------------------------------------------------------------- cameras
