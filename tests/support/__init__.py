"""The test suite's own helpers, imported as ``support.<module>`` (pytest puts ``tests/``
on the import path: ``pythonpath`` in pyproject.toml).

- :mod:`support.c3dfactory`: small C3D files written byte by byte;
- :mod:`support.calibfactory`: calibration files of each vendor's kind from known cameras;
- :mod:`support.c3dfuzz`: damaged C3D files and a runner that reads them in a worker;
- :mod:`support.generated`: committed generated files compared with a fresh run, on any CPU;
- :mod:`support.realdata`: where the real recordings are (``../shared/data/c3d``);
- :mod:`support.twins`: slow, obviously correct twins of the fast code.

Code that the benchmarks run too (the fuzzing harness, the raster cases, the naive
visibility loop, the reference kernels, headless Chromium) lives in ``benchmarks/``, and
the calibration writers in ``examples/``; the tests import them by name (both folders are
on pytest's pythonpath too), and neither imports from here.
"""
