"""Slow, obviously correct twins of camplace's fast code, in one place.

Each twin computes what its production counterpart computes from the definitions in
the docs, with formulas of its own: a twin that called the production helpers would
share their bugs and could not catch them.  A twin may use camplace's model types as
containers (a :class:`~camplace.model.Surface`'s origin, u, v, cell and shape; a
:class:`~camplace.model.Trial`'s positions) and the visibility state flags (the
encoding both sides must write), nothing else of camplace.

- :mod:`support.twins.raster`: the cone membership predicate on every cell centre;
- :mod:`support.twins.cones`: the occlusion cones of a frame, pair by pair;
- ``benchmarks/naive_visibility.py``: the exact pinhole test, camera by camera, pair by
  pair (kept with the benchmarks, whose ``bench_visibility.py`` times it; same rules);
- :mod:`support.twins.optimise`: every feasible camera set by enumeration, with its own
  azimuth and 3-D separations; a candidate's cost from the cells of its patch.

The tests that compare production code with a twin carry the ``twins`` marker; run
them with ``NUMBA_DISABLE_JIT=1`` and the kernels run as plain Python, so coverage.py
sees their lines (see ``docs/design-notes.md`` for the command).
"""
