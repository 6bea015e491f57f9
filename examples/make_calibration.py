"""Write the example lab's calibration files: ten Vicon cameras around the example walkway.

    python examples/make_calibration.py                 # rewrites examples/calibration/
    python examples/make_calibration.py --out /tmp/c    # somewhere else

The cameras are made up (no third-party data): ten marker cameras on the walls of
``examples/calibration/lab.yaml``, 2.5 to 2.9 m up, each aimed at its own point along the
walkway of ``examples/trials`` and rolled a little, 2048 x 1088 pixels with a 60° (about
34° vertical) field of view, and one reference video camera (which camplace leaves out).
They are written by ``calibration_writers.py`` beside this script (the test suite's
calibration factory uses the same writers) as a Vicon ``.xcp`` (``gait-lab.xcp``) and the
same cameras as a Qualisys ``.qca.txt`` and an OptiTrack ``.mcal``.  Deterministic, and
the same on every CPU: numbers are rounded to fixed decimals (rotations 6, millimetres 3,
metres 6, pixels 3), far above floating-point error, so the last bit of the maths cannot
reach the text.  The test suite reads the committed files and this script's output back
and checks that they hold the same cameras.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

import calibration_writers as cw  # beside this script
import numpy as np

HERE = Path(__file__).resolve().parent

#: (wall, x [m], y [m], z [m], aim point [m], roll [degrees]): the example lab's cameras.
CAMERAS = (
    ("x_min", -2.4, -1.2, 2.7, (1.2, 0.5, 0.9), 2.0),
    ("y_min", -0.5, -3.4, 2.8, (1.0, 0.3, 0.8), -3.0),
    ("y_min", 2.2, -3.4, 2.9, (2.2, 0.5, 0.7), 1.5),
    ("y_min", 4.9, -3.4, 2.8, (3.4, 0.6, 0.8), -1.0),
    ("x_max", 6.9, -1.3, 2.7, (3.2, 0.4, 0.9), 4.0),
    ("x_max", 6.9, 2.3, 2.6, (3.3, 0.6, 1.0), -2.0),
    ("y_max", 5.0, 4.4, 2.8, (3.4, 0.4, 0.8), 0.5),
    ("y_max", 2.3, 4.4, 2.9, (2.3, 0.5, 0.7), -1.5),
    ("y_max", -0.4, 4.4, 2.8, (1.1, 0.6, 0.8), 3.0),
    ("x_min", -2.4, 2.2, 2.5, (1.3, 0.5, 1.0), -4.0),
)
#: The reference video camera beside cam1 (tracks no markers: left out).
VIDEO = ((-2.4, 0.5, 1.6), (2.0, 0.5, 1.0))
SENSOR = (2048.0, 1088.0)
HFOV = 60.0


def cameras() -> list:
    """The example's cameras as :class:`calibration_writers.Known` records (Z up, metres)."""
    focal = SENSOR[0] / (2 * math.tan(math.radians(HFOV) / 2))
    out = []
    for i, (_, x, y, z, aim, roll) in enumerate(CAMERAS):
        pos = np.array([x, y, z])
        out.append(
            cw.Known(
                name=f"cam{i + 1}",
                id=str(2107100 + i),
                position=pos,
                rotation=cw.look_at(pos, aim, roll),
                sensor=SENSOR,
                focal=(focal, focal),
                principal=(SENSOR[0] / 2 + 2.5, SENSOR[1] / 2 - 1.75),
                residual_mm=round(0.18 + 0.013 * i, 3),
                residual_px=round(0.09 + 0.007 * i, 3),
                number=i + 1,
            )
        )
    pos, aim = np.array(VIDEO[0]), VIDEO[1]
    out.append(
        cw.Known(
            name="video1",
            id="2107199",
            position=pos,
            rotation=cw.look_at(pos, aim),
            sensor=(1920.0, 1080.0),
            focal=(1400.0, 1400.0),
            principal=(960.0, 540.0),
            kind="video",
            number=len(CAMERAS) + 1,
        )
    )
    return out


def files() -> dict[str, bytes]:
    """File name -> bytes of every example calibration file."""
    cams = cameras()
    return {
        "gait-lab.xcp": cw.encode(cw.vicon_xcp(cams, rounded=True)),
        "gait-lab.qca.txt": cw.encode(cw.qualisys_qca(cams, rounded=True)),
        "gait-lab.mcal": cw.encode(cw.optitrack_mcal(cams, rounded=True), "utf-16-le", b"\xff\xfe"),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE / "calibration"), help="folder to write to (default examples/calibration)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in files().items():
        tmp = out / f".{name}.tmp"
        tmp.write_bytes(data)
        os.replace(tmp, out / name)  # an interrupted run leaves the old file
        print(f"wrote {out / name} ({len(data):,} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
