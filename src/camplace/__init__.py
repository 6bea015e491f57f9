"""camplace: where to put motion-capture cameras.

The ray projection method (Manal & Gardinier, 2006) turns recorded marker trajectories
into occlusion maps of a lab's walls, floor and ceiling; a MILP then picks camera
positions that avoid the dark regions while keeping cameras well apart.

Everything the command line does is available from here::

    import camplace
    lab = camplace.load_lab("configs/gait-lab.yaml")
    trial = camplace.load_trial("walk01.c3d", lab)
    omap = camplace.occlusion_map([trial], lab)

and each command whole, results folder included (``camplace.run_solve``,
``camplace.run_compare``... with their option types, from :mod:`camplace.commands`)::

    result = camplace.run_solve(["walk01.c3d"], lab="configs/gait-lab.yaml",
                                request=camplace.SolveOptions(cameras=3), out="results")

Heavy modules (numba, cvxpy, matplotlib, ezc3d) are imported only when first used.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> module that defines it (imported on first access, so that
# ``import camplace`` and ``camplace --help`` stay fast)
_EXPORTS = {
    "CamplaceError": "camplace.errors",
    "ConfigError": "camplace.errors",
    "C3DError": "camplace.errors",
    "InfeasibleError": "camplace.errors",
    "CamplaceWarning": "camplace.errors",
    "Box": "camplace.model",
    "Surface": "camplace.model",
    "Trial": "camplace.model",
    "Cones": "camplace.model",
    "SurfaceMap": "camplace.model",
    "OcclusionMap": "camplace.model",
    "Camera": "camplace.model",
    "Layout": "camplace.model",
    "Lab": "camplace.model",
    "Mounting": "camplace.model",
    "Zone": "camplace.model",
    "load_lab": "camplace.io.lab",
    "parse_lab": "camplace.io.lab",
    "dump_lab": "camplace.io.lab",
    "load_trial": "camplace.io.c3d",
    "trial_info": "camplace.io.c3d",
    "save_map": "camplace.io.mapfile",
    "load_map": "camplace.io.mapfile",
    "make_cones": "camplace.mapping.cones",
    "segments_for": "camplace.body",
    "template_names": "camplace.body",
    "load_calibration": "camplace.io.calibration",
    "parse_calibration": "camplace.io.calibration",
    "Calibration": "camplace.io.calibration",
    "CalibratedCamera": "camplace.io.calibration",
    "CalibrationError": "camplace.io.calibration",
    "calibration_layout": "camplace.io.calibration",
    "read_layout": "camplace.io.calibration",
    "count_cones": "camplace.mapping.raster",
    "default_lab": "camplace.mapping.room",
    "load_trials": "camplace.io.c3d",
    "occlusion_map": "camplace.mapping.occlusion",
    "solve": "camplace.optimise.dispatch",
    "solve_layout": "camplace.optimise",
    "evaluate_layout": "camplace.optimise",
    "installer_info": "camplace.optimise",
    # the failure of one camera
    "single_failures": "camplace.optimise.failure",
    "layout_failures": "camplace.optimise.failure",
    # the predicted trajectory jump at each camera drop-in and drop-out
    "layout_jumps": "camplace.visibility.jumps",
    "layout_visibility": "camplace.optimise.failure",
    "save_layout": "camplace.io.layout",
    "load_layout": "camplace.io.layout",
    "plot_top_view": "camplace.render.plots",
    "plot_map": "camplace.render.plots",
    "Visibility": "camplace.visibility",
    "predict_visibility": "camplace.visibility",
    "Comparison": "camplace.assess.compare",
    "compare": "camplace.assess.compare",
    "observed_contributions": "camplace.assess.masks",
    "mask_agreement": "camplace.assess.masks",
    "MaskAgreement": "camplace.assess.masks",
    "plot_visibility_bars": "camplace.render.plots",
    "plot_observed_bars": "camplace.render.plots",
    # the commands layer: what each command does, results folder included
    "run_map": "camplace.commands",
    "run_solve": "camplace.commands",
    "run_evaluate": "camplace.commands",
    "run_compare": "camplace.commands",
    "run_masks": "camplace.commands",
    "run_info": "camplace.commands",
    "run_preview": "camplace.commands",
    "run_layout_convert": "camplace.commands",
    "run_lab_init": "camplace.commands",
    "run_layout_install": "camplace.commands",
    "TrialSelection": "camplace.commands",
    "MapOptions": "camplace.commands",
    "ScoreOptions": "camplace.commands",
    "SolveOptions": "camplace.commands",
    "VisibilityOptions": "camplace.commands",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str):
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'camplace' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
