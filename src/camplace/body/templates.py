"""Built-in body templates: which markers place the ends of which segment, as plain data.

A template is a list of :class:`TemplateSegment`; each end is either a :class:`Mean` of
markers (what a lab file's ``from``/``to`` can say) or an :class:`Estimate`, a joint
centre computed from markers by a published rule (see :mod:`camplace.body.segments` and
``docs/body.md``).  A :class:`Mean` may list alternatives (``SACR``, or ``RPSI`` with
``LPSI``): the first whose markers all are in the trial is used.

Marker names are matched like the C3D reader's globs: on the whole label or on the part
after its last ``:`` (``A22:RKNE`` is ``RKNE``).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Mean", "Estimate", "TemplateSegment", "Template", "TEMPLATES", "RADII"]


@dataclass(frozen=True)
class Mean:
    """An end placed at the mean of markers.  ``alternatives``: tuples of labels, the
    first whose markers all exist in the trial is used."""

    alternatives: tuple[tuple[str, ...], ...]

    def __init__(self, *alternatives):
        alts = tuple((a,) if isinstance(a, str) else tuple(a) for a in alternatives)
        if not alts or not all(alts) or not all(isinstance(m, str) for a in alts for m in a):
            raise ValueError(f"a Mean needs non-empty tuples of marker labels, got {alternatives!r}")
        object.__setattr__(self, "alternatives", alts)


#: The kinds of :class:`Estimate` (their formulas: :mod:`camplace.body.segments`).
ESTIMATE_KINDS = ("hip", "medial", "trunk_top")


@dataclass(frozen=True)
class Estimate:
    """An end computed from markers (a joint centre).

    ``kind``: ``"hip"`` (hip joint centre, Harrington et al. 2007, from the pelvis'
    ``rasi``, ``lasi`` and ``posterior`` inputs), ``"medial"`` (the ``lateral`` input moved
    ``offset`` [m] towards the midline along the pelvis' medio-lateral axis, from ``rasi``
    to ``lasi``) or ``"trunk_top"`` (``offset`` [m] above the pelvis centre along the
    pelvis' superior axis).  ``side``: ``"R"`` or ``"L"`` (the hip and medial kinds).
    ``inputs``: (role, :class:`Mean`) pairs.
    """

    kind: str
    inputs: tuple[tuple[str, Mean], ...]
    side: str = ""
    offset: float = 0.0

    def __post_init__(self):
        if self.kind not in ESTIMATE_KINDS:
            raise ValueError(f"estimate kind {self.kind!r}; expected one of {', '.join(ESTIMATE_KINDS)}")


@dataclass(frozen=True)
class TemplateSegment:
    """One segment of a template: a capsule of ``radius`` [m] between ``start`` and
    ``end`` (each a :class:`Mean` or an :class:`Estimate`)."""

    name: str
    start: Mean | Estimate
    end: Mean | Estimate
    radius: float


@dataclass(frozen=True)
class Template:
    """A built-in marker set's segments.  ``description`` says which marker set (and the
    files it was made for)."""

    name: str
    description: str
    segments: tuple[TemplateSegment, ...]


#: Capsule radii [m] of an average adult (docs/body.md: from segment circumferences and
#: breadths of anthropometric surveys, r = circumference / 2 pi, rounded).
RADII = {
    "trunk": 0.15,
    "pelvis": 0.12,
    "head": 0.10,
    "thigh": 0.08,
    "shank": 0.05,
    "foot": 0.04,
    "upper arm": 0.045,
    "forearm": 0.035,
}

#: Offsets [m] from the lateral knee / ankle marker to the joint centre, towards the
#: midline: half a typical adult knee (ankle) width plus a marker radius, as Plug-in Gait
#: places them (Davis et al. 1991) with the widths of an average adult (docs/body.md).
KNEE_OFFSET = 0.057
ANKLE_OFFSET = 0.042
#: Length [m] from the pelvis centre to the base of the neck, estimated along the
#: pelvis' superior axis when a marker set has no trunk markers (docs/body.md).
TRUNK_LENGTH = 0.50

SIDES = {"R": "right", "L": "left"}


def _m(*alts) -> Mean:
    if len(alts) == 1 and isinstance(alts[0], Mean):
        return alts[0]
    return Mean(*alts)


def _seg(name: str, start, end, kind: str) -> TemplateSegment:
    return TemplateSegment(name, start, end, RADII[kind])


def _pelvis_inputs(rasi, lasi, posterior) -> tuple[tuple[str, Mean], ...]:
    return (("rasi", _m(rasi)), ("lasi", _m(lasi)), ("posterior", _m(posterior)))


def _hip(side, pelvis) -> Estimate:
    return Estimate("hip", pelvis, side=side)


def _medial(side, lateral, pelvis, offset) -> Estimate:
    return Estimate("medial", (("lateral", _m(lateral)),) + pelvis[:2], side=side, offset=offset)


def _end(spec, side, pelvis, offset):
    """A knee/ankle end: ``("lateral", label)`` -> moved medially; else a Mean."""
    if isinstance(spec, tuple) and spec and spec[0] == "lateral":
        return _medial(side, spec[1], pelvis, offset)
    return spec if isinstance(spec, Estimate) else _m(spec)


def _legs(pelvis, names: dict, centre: Mean, trunk_top=None, hips=None) -> list[TemplateSegment]:
    """Pelvis, trunk and both legs of an anatomical marker set.

    ``names[side]`` = dict(knee=..., ankle=..., toe=...) where knee/ankle are
    ``("lateral", label)`` (moved medially) or a Mean / label (used as they are);
    ``trunk_top``: the trunk's upper end (None: estimated above the pelvis).
    """
    hips = hips or {s: _hip(s, pelvis) for s in "RL"}
    segs = [_seg("pelvis", hips["R"], hips["L"], "pelvis")]
    top = trunk_top or Estimate("trunk_top", pelvis, offset=TRUNK_LENGTH)
    segs.append(_seg("trunk", centre, top, "trunk"))
    for s in "RL":
        n = names[s]
        knee = _end(n["knee"], s, pelvis, KNEE_OFFSET)
        ankle = _end(n["ankle"], s, pelvis, ANKLE_OFFSET)
        segs.append(_seg(f"{SIDES[s]} thigh", hips[s], knee, "thigh"))
        segs.append(_seg(f"{SIDES[s]} shank", knee, ankle, "shank"))
        # the foot's axis as Plug-in Gait's: ankle centre to toe (the heel is not needed)
        segs.append(_seg(f"{SIDES[s]} foot", ankle, _m(n["toe"]), "foot"))
    return segs


def _arms(shoulder: dict, elbow: dict, wrist: dict) -> list[TemplateSegment]:
    segs = []
    for s in "RL":
        segs.append(_seg(f"{SIDES[s]} upper arm", _m(shoulder[s]), _m(elbow[s]), "upper arm"))
        segs.append(_seg(f"{SIDES[s]} forearm", _m(elbow[s]), _m(wrist[s]), "forearm"))
    return segs


def _pig_names():
    return {s: dict(knee=("lateral", f"{s}KNE"), ankle=("lateral", f"{s}ANK"), toe=f"{s}TOE") for s in "RL"}


# --------------------------------------------------------------------------- the sets

_PIG_POSTERIOR = _m("SACR", ("RPSI", "LPSI"))
_PIG_PELVIS = _pelvis_inputs("RASI", "LASI", _PIG_POSTERIOR)
_PIG_CENTRE = _m(("RASI", "LASI", "SACR"), ("RASI", "LASI", "RPSI", "LPSI"))


def _plug_in_gait_full() -> Template:
    segs = _legs(_PIG_PELVIS, _pig_names(), _PIG_CENTRE, trunk_top=_m(("C7", "CLAV")))
    segs.append(_seg("head", _m(("C7", "CLAV")), _m(("LFHD", "RFHD", "LBHD", "RBHD")), "head"))
    segs += _arms({s: f"{s}SHO" for s in "RL"}, {s: f"{s}ELB" for s in "RL"}, {s: _m((f"{s}WRA", f"{s}WRB"), f"{s}WRI") for s in "RL"})
    return Template(
        "plug-in-gait",
        "Plug-in Gait / CGM1-2 full body (head LFHD..RBHD, thorax C7 T10 CLAV STRN, arms SHO ELB WRA WRB, "
        "pelvis ASIS + SACR or PSIS, legs KNE ANK HEE TOE)",
        tuple(segs),
    )


def _plug_in_gait_lower() -> Template:
    return Template(
        "plug-in-gait-lower",
        "Plug-in Gait / CGM1-2.4 lower body and Helen Hayes (RASI LASI, SACR or RPSI LPSI, THI KNE TIB ANK HEE TOE); "
        "trunk estimated above the pelvis",
        tuple(_legs(_PIG_PELVIS, _pig_names(), _PIG_CENTRE)),
    )


def _helen_hayes_mac() -> Template:
    pelvis = _pelvis_inputs("RASI", "LASI", _m("SACR", "VSAC"))
    centre = _m(("RASI", "LASI", "SACR"), ("RASI", "LASI", "VSAC"))
    names = {s: dict(knee=("lateral", f"{s}KNE"), ankle=("lateral", f"{s}ANK"), toe=_m(f"{s}TOE", f"{s}.TO")) for s in "RL"}
    segs = _legs(pelvis, names, centre, trunk_top=_m(("RSHO", "LSHO")))
    segs.append(_seg("head", _m(("RSHO", "LSHO")), _m(("FHEA", "RHEA"), "THEA"), "head"))
    segs += _arms({s: f"{s}SHO" for s in "RL"}, {s: f"{s}ELB" for s in "RL"}, {s: f"{s}WRI" for s in "RL"})
    return Template(
        "helen-hayes",
        "Helen Hayes as Motion Analysis writes it (RASI LASI VSAC or SACR, THI KNE SHA ANK HEE TOE, "
        "SHO ELB WRI, head FHEA RHEA THEA): Walk1, newwalk, sample21",
        tuple(segs),
    )


def _type2() -> Template:
    # c3d.org sample_10 TYPE-2: H sacrum, R / B right / left ASIS, F thigh wand,
    # K knee, B shank wand, A ankle, D toe (from the marker positions)
    pelvis = _pelvis_inputs("R", "B", "H")
    names = {s: dict(knee=("lateral", f"{s}K"), ankle=("lateral", f"{s}A"), toe=f"{s}D") for s in "RL"}
    return Template(
        "c3d-type2",
        "c3d.org sample_10 TYPE-2 short names (H sacrum, R B ASIS, RF RK RB RA RD ...); trunk estimated",
        tuple(_legs(pelvis, names, _m(("R", "B", "H")))),
    )


def _type3() -> Template:
    # c3d.org sample_10 TYPE-3: lateral and medial knee (RLKN/RMKN) and malleoli
    # (RLMA lateral, RANK medial), so the joint centres are the means
    pelvis = _pelvis_inputs("RASI", "LASI", "SACR")
    names = {s: dict(knee=_m((f"{s}LKN", f"{s}MKN")), ankle=_m((f"{s}LMA", f"{s}ANK")), toe=f"{s}TOE") for s in "RL"}
    return Template(
        "c3d-type3",
        "c3d.org sample_10 TYPE-3 (RASI LASI SACR, RTRC, lateral + medial knee RLKN RMKN, malleoli RLMA RANK, "
        "RTIB RTUB RHEE RTOE); trunk estimated",
        tuple(_legs(pelvis, names, _m(("RASI", "LASI", "SACR")))),
    )


def _amass_lower() -> Template:
    # c3d.org sample_01 Eb015: a four-marker pelvis plate (PV1 PV3 behind, PV2 pv4 in
    # front; right = PV1 PV2) stands in for the ASIS and sacrum; cluster centroids
    # place the knee (thigh + shank clusters) and the ankle (shank + foot clusters)
    pelvis = _pelvis_inputs("PV2", _m("pv4", "PV4"), _m(("PV1", "PV3")))
    names = {}
    for s in "RL":
        th = tuple(f"{s}TH{i}" for i in range(1, 5))
        sk = tuple(f"{s}SK{i}" for i in range(1, 5))
        ft = tuple(f"{s}FT{i}" for i in range(1, 4))
        names[s] = dict(knee=_m(th + sk), ankle=_m(sk + ft), toe=ft)
    centre = _m(("PV1", "PV2", "PV3", "pv4"), ("PV1", "PV2", "PV3", "PV4"))
    return Template(
        "amass-clusters-lower",
        "c3d.org sample_01 Eb015 cluster set (pelvis plate PV1-PV4, RTH1-4, RSK1-4, RFT1-3); trunk estimated",
        tuple(_legs(pelvis, names, centre)),
    )


def _amass_full() -> Template:
    # c3d.org sample_02 pc_real/dec_int: three-marker clusters only (no anatomical
    # landmark), so every end is a mean of cluster markers (docs/body.md)
    def c(name):
        return tuple(f"{name}{i}" for i in range(1, 4))

    pv, ta = c("RPV"), c("RTA")
    segs = [
        _seg("pelvis", _m(pv), _m(c("RTH") + c("LTH")), "pelvis"),
        _seg("trunk", _m(pv), _m(ta), "trunk"),
    ]
    for s in "RL":
        th, sk, ft, ar, fa = c(f"{s}TH"), c(f"{s}SK"), c(f"{s}FT"), c(f"{s}AR"), c(f"{s}FA")
        segs += [
            _seg(f"{SIDES[s]} thigh", _m(pv + th), _m(th + sk), "thigh"),
            _seg(f"{SIDES[s]} shank", _m(th + sk), _m(sk + ft), "shank"),
            _seg(f"{SIDES[s]} foot", _m(sk + ft), _m(ft), "foot"),
            _seg(f"{SIDES[s]} upper arm", _m(ta + ar), _m(ar + fa), "upper arm"),
            _seg(f"{SIDES[s]} forearm", _m(ar + fa), _m(fa), "forearm"),
        ]
    return Template(
        "amass-clusters-full",
        "c3d.org sample_02 pc_real/dec_int full-body clusters (RPV RTA, RTH RSK RFT, RAR RFA, ...1-3)",
        tuple(segs),
    )


def _qualisys_hybrid() -> Template:
    pelvis = _pelvis_inputs("R_ASIS", "L_ASIS", "SACRUM")
    names = {}
    for s in "RL":
        # markers 1 and 3, 2 and 4 of a cluster are diagonal (their midpoints agree with
        # the centroid within 2-11 mm): the 2-4 pairs, the ones seen most, place the knee
        th = (f"{s}_THIGH_2", f"{s}_THIGH_4")
        sk = (f"{s}_SHANK_2", f"{s}_SHANK_4")
        names[s] = dict(knee=_m(th + sk), ankle=_m(f"{s}_HEEL"), toe=(f"{s}_MT_1", f"{s}_MT_5"))
    return Template(
        "qualisys-hybrid",
        "Qualisys sample_26 hybrid set (R_ASIS L_ASIS SACRUM, R_THIGH_1-4, R_SHANK_1-4, R_HEEL R_MT_1 R_MT_5); trunk estimated",
        tuple(_legs(pelvis, names, _m(("R_ASIS", "L_ASIS", "SACRUM")))),
    )


def _qualisys_anatomical() -> Template:
    pelvis = _pelvis_inputs("r_asis", "l_asis", "sacrum")
    names = {
        s: dict(knee=("lateral", f"{s.lower()}_knjntln"), ankle=("lateral", f"{s.lower()}_ankle"), toe=f"{s.lower()}_toe") for s in "RL"
    }
    segs = _legs(pelvis, names, _m(("r_asis", "l_asis", "sacrum")), trunk_top=_m(("r_shoulder", "l_shoulder")))
    return Template(
        "qualisys-anatomical",
        "Qualisys sample_26 Capture set (r_asis l_asis sacrum, r_suppat r_knjntln r_tubtib r_ankle r_heel r_toe, r_shoulder th12)",
        tuple(segs),
    )


def _codamotion() -> Template:
    pelvis = _pelvis_inputs("R.ASIS", "L.ASIS", _m(("R.PSIS", "L.PSIS")))
    names = {s: dict(knee=("lateral", f"{s}.Knee"), ankle=("lateral", f"{s}.Ankle"), toe=f"{s}.Toe") for s in "RL"}
    return Template(
        "codamotion",
        "Codamotion gait wands (R.ASIS L.ASIS R.PSIS L.PSIS, R.Knee R.Ankle R.Heel R.Toe, wands); trunk estimated",
        tuple(_legs(pelvis, names, _m(("R.ASIS", "L.ASIS", "R.PSIS", "L.PSIS")))),
    )


def _motion_monitor() -> Template:
    pelvis = _pelvis_inputs("RASI", "LASI", _m("VSAC", ("RPSI", "LPSI")))
    names = {s: dict(knee=("lateral", f"{s}LFC"), ankle=("lateral", f"{s}LMA"), toe=f"{s}TOE") for s in "RL"}
    return Template(
        "motion-monitor",
        "Innovative Sports Training set (RASI LASI VSAC RPSI, RGRT RTHI RLFC RTTB RSHA RLMA RPM1 RCAL RTOE); trunk estimated",
        tuple(_legs(pelvis, names, _m(("RASI", "LASI", "VSAC"), ("RASI", "LASI", "RPSI", "LPSI")))),
    )


def _qtm_acromion() -> Template:
    pelvis = _pelvis_inputs("RASI", "LASI", "SACR")
    names = {s: dict(knee=("lateral", f"{s}KNE"), ankle=("lateral", f"{s}ANK"), toe=f"{s}LA_TOE") for s in "RL"}
    segs = _legs(pelvis, names, _m(("RASI", "LASI", "SACR")), trunk_top=_m(("RACROM", "LACROM")))
    return Template(
        "qtm-acromion",
        "QTM clinical set of C3D-parser AUC (RACROM LACROM T2 STER_NOTCH, RASI LASI SACR, RTROC RTHI RKNE RFIB RTIB RANK RHEE RLA_TOE)",
        tuple(segs),
    )


def _trochanter() -> Template:
    # c3d.org sample_27 kyowadengyo: no pelvis frame; the greater trochanters (LTRO RTRO)
    # stand in for the hip centres
    segs = [
        _seg("pelvis", _m("RTRO"), _m("LTRO"), "pelvis"),
        _seg("trunk", _m(("RTRO", "LTRO")), _m(("RSHO", "LSHO")), "trunk"),
    ]
    for s in "RL":
        segs += [
            _seg(f"{SIDES[s]} thigh", _m(f"{s}TRO"), _m(f"{s}KNE"), "thigh"),
            _seg(f"{SIDES[s]} shank", _m(f"{s}KNE"), _m(f"{s}ANK"), "shank"),
            _seg(f"{SIDES[s]} foot", _m(f"{s}ANK"), _m(f"{s}MT5"), "foot"),
        ]
    return Template(
        "trochanter",
        "trochanter-based set of c3d.org sample_27 (LSHO RSHO PELR LTRO RTRO LKNE RKNE LANK RANK LMT5 RMT5)",
        tuple(segs),
    )


def _biogesta() -> Template:
    # c3d.org sample_30 marche281 (French names, G gauche = left, D droite = right):
    # GT grand trochanter, CSS cuisse (thigh wand), CDI / CDE condyle interne / externe,
    # TB tibia wand, TLN talon (heel), MT1 MT5, EPL epaule, CD coude, PGT poignet,
    # MN main, TMP tempe, MNTN menton; no ASIS and no malleoli, so the trochanters stand
    # in for the hips and the heel for the ankle
    side = {"R": "D", "L": "G"}
    segs = [
        _seg("pelvis", _m("GTD"), _m("GTG"), "pelvis"),
        _seg("trunk", _m(("GTD", "GTG")), _m(("EPLD", "EPLG")), "trunk"),
        _seg("head", _m("C7"), _m(("TMPD", "TMPG")), "head"),
    ]
    for s in "RL":
        x = side[s]
        knee = _m((f"CDI{x}", f"CDE{x}"))
        segs += [
            _seg(f"{SIDES[s]} thigh", _m(f"GT{x}"), knee, "thigh"),
            _seg(f"{SIDES[s]} shank", knee, _m(f"TLN{x}"), "shank"),
            _seg(f"{SIDES[s]} foot", _m(f"TLN{x}"), _m((f"MT1{x}", f"MT5{x}")), "foot"),
            _seg(f"{SIDES[s]} upper arm", _m(f"EPL{x}"), _m(f"CD{x}"), "upper arm"),
            _seg(f"{SIDES[s]} forearm", _m(f"CD{x}"), _m(f"PGT{x}"), "forearm"),
        ]
    return Template(
        "biogesta",
        "Biogesta French set of c3d.org sample_30 marche281 (GTD GTG, CDID CDED, TLND MT1D MT5D, EPLD CDD PGTD, C7 TMPD TMPG ...)",
        tuple(segs),
    )


_BUILDERS = (
    _plug_in_gait_full,
    _plug_in_gait_lower,
    _helen_hayes_mac,
    _type2,
    _type3,
    _amass_lower,
    _amass_full,
    _qualisys_hybrid,
    _qualisys_anatomical,
    _codamotion,
    _motion_monitor,
    _qtm_acromion,
    _trochanter,
    _biogesta,
)

#: Built-in templates by name, in the order ``template: auto`` breaks ties in.
TEMPLATES: dict[str, Template] = {t.name: t for t in (b() for b in _BUILDERS)}
