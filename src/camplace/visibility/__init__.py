"""Predicted visibility: which markers each camera of a layout sees, frame by frame.

The occlusion map says where a camera would suffer; this module says, for cameras at
given positions, *which* marker each one loses in *which* frame (the paper's Figures 3
and 4, predicted instead of read from the C3D camera mask).

The exact test (a pinhole view from the camera centre)
------------------------------------------------------
From camera centre ``C``, marker i (centre ``p_i``, radius ``r_i``) is a disc of angular
radius ``alpha_i = asin(r_i / |p_i - C|)`` (90° when the camera is inside the marker)
around the direction ``u_i = (p_i - C) / |p_i - C|``.  Markers i and j *conflict* when

    angle(u_i, u_j) < alpha_i + alpha_j + margin

where ``margin`` (default 0) is the merge margin: how far apart [rad] two blobs must be
for the camera to keep them apart.  It is given in degrees, or in pixels converted with
the camera's resolution and field of view (:func:`pixel_angle_deg`).

Which marker is lost
--------------------
For a conflicting pair, with ``n`` the marker nearer the camera and ``f`` the farther:

- **hidden**: if the far disc lies entirely inside the near one
  (``angle + alpha_f <= alpha_n``, margin not applied), only ``f`` is lost: the camera
  images ``n`` as a clean, complete disc and cannot see ``f`` at all;
- **merged**: otherwise *both* are lost: the two discs (or, with a margin, two blobs too
  close to split) make one blob whose centroid belongs to neither marker, so the camera
  contributes to neither reconstruction (or, worse, to a wrong one).  This is the
  conservative reading; ``lost="far"`` counts only the farther marker of a merged pair
  as lost (an optimistic bound, for systems whose blob fitting recovers the nearer,
  mostly visible marker).  At lab distances the discs of two markers of similar size
  differ in angular size by very little, so a near marker almost never covers a far one
  completely: nearly every conflict is a merge, and the rule matters.

A marker is also not seen when it is **outside** the field of view (when one is given:
a circular cone of full angle ``fov_deg`` about the optical axis, the camera aimed at
the target point); a marker outside the view is not imaged, so it hides nothing either.
Markers missing from the data in a frame (gaps) are **missing**, neither seen nor lost.

Body segments and obstacles
---------------------------
Given body segments (:class:`~camplace.model.Segments`, per frame), a camera at ``P``
cannot see marker m (centre ``p``, radius ``r``) through segment s when the segment from
``p`` to ``P`` passes closer than ``rho = min(R_s, max(0, d - r))`` to s's axis segment,
``d`` the distance from ``p`` to that axis (**body**); the markers that place one of s's
ends are never hidden by it, and absent segments (NaN ends) hide nothing.  Given
obstacles (:class:`~camplace.model.Obstacle`), it cannot see m when that segment passes
through an obstacle's open interior (**obstacle**); samples of a marker inside an
obstacle are left out of its shadow.  A marker lost to either is not imaged: like one
outside the view, it takes part in no pair test.

Pairs whose spheres overlap (closer than the sum of their radii: duplicated or virtual
points, or labelling errors) are skipped, as the map skips them (they have no cone).

Agreement with the map (the cone test)
--------------------------------------
The map counts, for each ordered pair (i, j), the cone with apex at the midpoint, axis
towards j and ``sin(theta) = 2 r_j / |p_i - p_j|``.  Cut both by the plane through
``C``, ``p_i`` and ``p_j``: the exact test becomes two circles seen from a point, whose
angular intervals just touch along a common *internal* tangent, and the internal
tangents of two equal circles cross at the midpoint with exactly that half-angle.  So
**for equal radii and no margin, the exact test and the cone test agree at every camera
position beyond the two markers, at any distance, not only in the far field**: a camera
on a map cell with zero count has no predicted merge, and the count of a cell is the
number of (frame, pair) conflicts a camera there would suffer.  They differ

- between the markers: the nappe starts at the midpoint, where a camera would see the
  two markers in opposite directions (the cone test says lost, the exact test seen);
- for unequal radii: the exact boundary is the internal tangent cone, with its apex at
  the internal centre of similitude (``r_i / (r_i + r_j)`` of the way from i to j) and
  ``sin(theta) = (r_i + r_j) / |p_i - p_j|``, while the map uses the midpoint and
  ``2 r_j``: the map over-counts on the side of the larger marker and under-counts on the
  other, even far away;
- with a merge margin: an angular margin adds about ``margin * distance`` to the
  separation needed, so the exact region widens with distance and is no longer a cone;
- with a field of view, which the map does not know.

Where things are
----------------
Shaped like :mod:`camplace.mapping.raster`: :mod:`~camplace.visibility.predict` validates and
packs the inputs (:func:`predict_states` for arrays, :func:`visibility` for a layout
and trials); the numba kernel in :mod:`camplace.visibility._kernel` sees only arrays and
scalars and runs in parallel over (camera, frame) tasks that each own their output row;
:mod:`~camplace.visibility.result` holds the :class:`Visibility` result and its
figures; :mod:`~camplace.visibility.states` the state flags;
:mod:`~camplace.visibility.jumps` the predicted trajectory jump at each change of a
marker's camera set (the ray-error model and the least-squares point's covariance).  ``benchmarks/naive_visibility.py``
is the kernel's slow, obvious twin (``atan2`` angles and ``asin`` radii, pair by pair;
segment distances from end-point distances and the lines' closest points; slab tests).
"""

from __future__ import annotations

from camplace.visibility.predict import (
    LOST_RULES,
    camera_views,
    check_fov,
    check_lost,
    merge_margin_rad,
    overlapping_pairs,
    pixel_angle_deg,
    predict_states,
    predict_visibility,
    visibility,
)
from camplace.visibility.result import MIN_CAMERAS, Visibility, label_index
from camplace.visibility.states import BODY, CAUSES, FACING, HIDDEN, LOST, MERGED, MISSING, OBSTACLE, OUTSIDE

__all__ = [
    "BODY",
    "CAUSES",
    "FACING",
    "HIDDEN",
    "LOST",
    "MERGED",
    "MIN_CAMERAS",
    "LOST_RULES",
    "MISSING",
    "OBSTACLE",
    "OUTSIDE",
    "Visibility",
    "camera_views",
    "check_fov",
    "check_lost",
    "label_index",
    "merge_margin_rad",
    "overlapping_pairs",
    "pixel_angle_deg",
    "predict_states",
    "predict_visibility",
    "visibility",
]
