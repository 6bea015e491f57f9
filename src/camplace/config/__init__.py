"""The config schema: every key of a lab file, a layout file and the command line,
declared once (:mod:`.schema`: path, check, unit, default, choices, doc), the checks of a
value against it (:mod:`.validate`), and how durations are written (:mod:`.units`).

The bottom layer above the errors: standard library only, so that the command line
parses and shows ``--help`` without NumPy.  A new lab key or shared option is a field in
:mod:`.schema`; its reader is in :mod:`camplace.io.lab`, its flag in :mod:`camplace.cli`.
"""
