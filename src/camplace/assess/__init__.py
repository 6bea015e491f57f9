"""Judging layouts: :mod:`.compare` (layouts side by side: scores, predicted and observed
drop-out), :mod:`.explain` (which markers a camera at a place loses, and why) and
:mod:`.masks` (the prediction against the lab's own C3D camera masks).

Above :mod:`camplace.optimise` (a comparison scores each layout as a solve would) and
below :mod:`camplace.render`: results here are data; pictures and reports are drawn there.
"""
