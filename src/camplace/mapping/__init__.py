"""Trials -> shapes that hide markers -> counts on the lab's surfaces (the occlusion map).

The ray projection method's data path: :mod:`.cones` (the paper's cones of marker pairs),
:mod:`.raster` (cones and the body's and obstacles' shadows counted on every surface
cell, numba kernels), :mod:`.chunks` and :mod:`.counts` (one trial, layer by layer, in
bounded memory), :mod:`.parallel` (many trials on processes or a Dask cluster),
:mod:`.room` (the default lab around the movement, the checks of a trial against a
room) and :mod:`.occlusion` (:func:`~.occlusion.occlusion_map`, the map end to end).

A new occluder is a layer here: its shapes and kernel in :mod:`.raster`, its pass in
:mod:`.counts`, its name in :data:`camplace.model.LAYERS`.
"""
