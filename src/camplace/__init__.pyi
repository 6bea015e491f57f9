"""Type stub of camplace's lazy public API (see ``__init__.py``): the names that
``camplace.__getattr__`` imports on first access, declared for type checkers and IDEs.

Generated from ``camplace._EXPORTS`` by ``python tests/test_public_api.py --write``;
tests/test_public_api.py holds the two equal.
"""

from camplace.errors import (
    CamplaceError as CamplaceError,
    ConfigError as ConfigError,
    C3DError as C3DError,
    InfeasibleError as InfeasibleError,
    CamplaceWarning as CamplaceWarning,
)
from camplace.model import (
    Box as Box,
    Surface as Surface,
    Trial as Trial,
    Cones as Cones,
    SurfaceMap as SurfaceMap,
    OcclusionMap as OcclusionMap,
    Camera as Camera,
    Layout as Layout,
    Lab as Lab,
    Mounting as Mounting,
    Zone as Zone,
)
from camplace.io.lab import (
    load_lab as load_lab,
    parse_lab as parse_lab,
    dump_lab as dump_lab,
)
from camplace.io.c3d import (
    load_trial as load_trial,
    trial_info as trial_info,
    load_trials as load_trials,
)
from camplace.io.mapfile import (
    save_map as save_map,
    load_map as load_map,
)
from camplace.mapping.cones import (
    make_cones as make_cones,
)
from camplace.body import (
    segments_for as segments_for,
    template_names as template_names,
)
from camplace.io.calibration import (
    load_calibration as load_calibration,
    parse_calibration as parse_calibration,
    Calibration as Calibration,
    CalibratedCamera as CalibratedCamera,
    CalibrationError as CalibrationError,
    calibration_layout as calibration_layout,
    read_layout as read_layout,
)
from camplace.mapping.raster import (
    count_cones as count_cones,
)
from camplace.mapping.room import (
    default_lab as default_lab,
)
from camplace.mapping.occlusion import (
    occlusion_map as occlusion_map,
)
from camplace.optimise.dispatch import (
    solve as solve,
)
from camplace.optimise import (
    solve_layout as solve_layout,
    evaluate_layout as evaluate_layout,
    installer_info as installer_info,
)
from camplace.optimise.failure import (
    single_failures as single_failures,
    layout_failures as layout_failures,
    layout_visibility as layout_visibility,
)
from camplace.visibility.jumps import (
    layout_jumps as layout_jumps,
)
from camplace.io.layout import (
    save_layout as save_layout,
    load_layout as load_layout,
)
from camplace.render.plots import (
    plot_top_view as plot_top_view,
    plot_map as plot_map,
    plot_visibility_bars as plot_visibility_bars,
    plot_observed_bars as plot_observed_bars,
)
from camplace.visibility import (
    Visibility as Visibility,
    predict_visibility as predict_visibility,
)
from camplace.assess.compare import (
    Comparison as Comparison,
    compare as compare,
)
from camplace.assess.masks import (
    observed_contributions as observed_contributions,
    mask_agreement as mask_agreement,
    MaskAgreement as MaskAgreement,
)
from camplace.commands import (
    run_map as run_map,
    run_solve as run_solve,
    run_evaluate as run_evaluate,
    run_compare as run_compare,
    run_masks as run_masks,
    run_info as run_info,
    run_preview as run_preview,
    run_layout_convert as run_layout_convert,
    run_lab_init as run_lab_init,
    run_layout_install as run_layout_install,
    TrialSelection as TrialSelection,
    MapOptions as MapOptions,
    ScoreOptions as ScoreOptions,
    SolveOptions as SolveOptions,
    VisibilityOptions as VisibilityOptions,
)

__version__: str

__all__ = [
    "Box",
    "C3DError",
    "CalibratedCamera",
    "Calibration",
    "CalibrationError",
    "Camera",
    "CamplaceError",
    "CamplaceWarning",
    "Comparison",
    "Cones",
    "ConfigError",
    "InfeasibleError",
    "Lab",
    "Layout",
    "MapOptions",
    "MaskAgreement",
    "Mounting",
    "OcclusionMap",
    "ScoreOptions",
    "SolveOptions",
    "Surface",
    "SurfaceMap",
    "Trial",
    "TrialSelection",
    "Visibility",
    "VisibilityOptions",
    "Zone",
    "calibration_layout",
    "compare",
    "count_cones",
    "default_lab",
    "dump_lab",
    "evaluate_layout",
    "installer_info",
    "layout_failures",
    "layout_jumps",
    "layout_visibility",
    "load_calibration",
    "load_lab",
    "load_layout",
    "load_map",
    "load_trial",
    "load_trials",
    "make_cones",
    "mask_agreement",
    "observed_contributions",
    "occlusion_map",
    "parse_calibration",
    "parse_lab",
    "plot_map",
    "plot_observed_bars",
    "plot_top_view",
    "plot_visibility_bars",
    "predict_visibility",
    "read_layout",
    "run_compare",
    "run_evaluate",
    "run_info",
    "run_lab_init",
    "run_layout_convert",
    "run_layout_install",
    "run_map",
    "run_masks",
    "run_preview",
    "run_solve",
    "save_layout",
    "save_map",
    "segments_for",
    "single_failures",
    "solve",
    "solve_layout",
    "template_names",
    "trial_info",
    "__version__",
]
