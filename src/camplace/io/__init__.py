"""Readers and writers: the only package that touches files.

``c3d`` is the only module that imports ezc3d, ``lab`` the only one that imports yaml.
Readers return :mod:`camplace.model` types.
"""
