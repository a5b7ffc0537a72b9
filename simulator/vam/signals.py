"""The signal table of the whole VAM plant (``vam-plant``), in the feed section's ``Signal`` type.

Built from ``simulator/data/vam_plant/reference.json`` (its numbers are not restated here):

- the 43 measurements of W2 Appendix 3 with the tags reference.json proposes (``PC130.PV`` is
  the gas-loop (absorber) pressure, ``PC131.PV`` the vaporizer pressure, ``AI190.CO2`` the
  recycle-gas analyser, ...), normal value = Appendix 3, span = the loop's CV span (W2 App. 2)
  where the measurement is a loop's PV, else ours (below);
- for each of the 26 loops (W2 App. 2, W3s pairing) its set value ``<tag>.SV`` and output
  ``<tag>.MV`` (the MV of App. 1 in engineering units, settable in MAN over the App. 1 range),
  and for the four fixed flow loops (FC161, FC181, FC182, FC130) a ``<tag>.PV`` = the flow the
  element delivers;
- the feed-section tags with their meaning (reference.json ``tags.seed_correspondence``):
  ``FI101.PV`` the fresh C2H4 flow through PCV101, ``FI130.PV`` the flow through LCV130,
  ``TI130.PV`` / ``LC130.PV`` the vaporizer V130 temperature and level, and the hidden true
  values ``V130.P`` / ``V130.L``; plus the hidden peak reactor temperature ``TI140.PEAK``.

Display units follow the feed section (``simulator/signals.py``) so the two plants read alike:
pressures MPaG, flows kmol/h, levels and the bypass ratio %, compositions mol %, duties
Mcal/min, temperatures degC. The model's internal units are W3's (psia, kmol/min, kcal/min,
fractions); :class:`Scaling` converts, with ``P_ATM_PSIA`` as the gauge zero.

Locations (``Signal.read``): ``TRANSMITTER`` + a measurement tag = column of the model's
readings (with transmitter faults), ``PROCESS`` + a name = a process value (``true:<tag>`` the
faultless measurement, ``mv:<i>`` the delivered MV i (0-based), ``fresh_c2h4``,
``reactor_peak_temperature``), ``INPUT`` + ``<tag>.SV`` / ``<tag>.MV`` = the controller's set
value / output. ``writes`` names the same controller field.

Limits and their sources:

- trips (W2 Control Requirements a) 1-3, 11, p.11; W1 §4.2 p.873-874: "will shut down the
  process via interlocks", not coded in W2's model): gas-loop pressure > 140 psia (PC130.PV,
  and PC131.PV, the vaporizer end of the loop), O2 > 8 mol % anywhere in the gas loop (AI140.O2
  at the reactor inlet, where the fresh O2 enters, and AI190.O2 in the recycle), peak reactor
  temperature > 200 degC (TI140.PEAK). The action is ours: the interlock shuts the fresh O2
  (MV 1 to 0), which stops both reactions (W1 Eqs. 1-2 need O2).
- alarms: levels 10 / 90 % (W2 a) 4, W1 §4.2; the HAc tank too, ours by the same rule); the
  reactor feed (TC131.PV) and FEHE hot exit (TC150.PV) low at 130 degC (W2 a) 5, 6); HAc in the
  organic product high at 0.06 mol % (W2 a) 7) and VAc in the column bottom high at 0.01 mol %
  (W2 a) 8); ours: gas-loop pressure high at 135 psia and reactor-inlet O2 high at 7.8 mol %
  (a margin below the trips, so an operator is warned before the interlock acts).
- settable ranges: a set value over its loop's CV span (W2 App. 2), narrowed to the 10-90 %
  level band (W2 a) 4) for level loops and kept below the 140 psia and 8 mol % trips for the
  pressure and O2 loops (ours); a fixed loop's set value and every output over the App. 1 MV
  range (W2 App. 1). Rate limits (ours): a set value moves at most 5 % of its span per minute,
  an output 10 % of its range per minute (the feed section's assumption for its valves).
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

from opsynth.simulator.signals import (
    SAME_UNIT,
    AlarmLimit,
    Location,
    Origin,
    Scaling,
    Side,
    Signal,
    SignalKind,
)

PSI_IN_KPA = 6.894757293168361
"""kPa per psi (NIST: 1 lbf/in2 = 6.894 757 293 168 kPa)."""
P_ATM_PSIA = 101.325 / PSI_IN_KPA
"""Standard atmosphere in psia (the gauge zero of the MPaG display)."""

PSIA_TO_MPAG = Scaling(multiply=PSI_IN_KPA, divide=1000.0, gauge=True)
PER_MIN_TO_PER_H = Scaling(multiply=60.0)
FRACTION_TO_PERCENT = Scaling(multiply=100.0)
KCAL_TO_MCAL = Scaling(divide=1000.0)

_DISPLAY: dict[str, tuple[str, Scaling]] = {
    "psia": ("MPaG", PSIA_TO_MPAG),
    "kmol/min": ("kmol/h", PER_MIN_TO_PER_H),
    "fraction of working level volume": ("%", FRACTION_TO_PERCENT),
    "mol fraction": ("mol%", FRACTION_TO_PERCENT),
    "degC": ("degC", SAME_UNIT),
    "kcal/min": ("Mcal/min", KCAL_TO_MCAL),
    "fraction (dimensionless)": ("%", FRACTION_TO_PERCENT),
}

SRC_APP1 = "W2 Appendix 1 (MV range), p.15"
SRC_APP2 = "W2 Appendix 2 (CV span), p.16"
SRC_RATE = "ours: a set value moves <= 5 % of its span per minute, an output <= 10 % of its range"
TRIP_SOURCE = "W2 Control Requirements a) 1-3 and 11, p.11; W1 section 4.2, p.873-874"
TRIP_ACTION = "interlock shuts the fresh O2 feed (MV 1 = 0) [ours]: no O2, no reaction"

# Trip limits (psia, mol fraction, degC: the sources' units) and alarm limits, by tag.
_TRIP_HI: dict[str, float] = {
    "PC130.PV": 140.0,
    "PC131.PV": 140.0,
    "AI140.O2": 0.08,
    "AI190.O2": 0.08,
    "TI140.PEAK": 200.0,
}
_ALARM_LO: dict[str, float] = {"TC131.PV": 130.0, "TC150.PV": 130.0}
_ALARM_HI: dict[str, float] = {
    "AI211.HAc": 0.0006,
    "AI200.VAc": 0.0001,
    "PC130.PV": 135.0,
    "PC131.PV": 135.0,
    "AI140.O2": 0.078,
}
_LEVEL_BAND = (0.10, 0.90)
# Where a set value must stay below a trip (ours): the pressure and O2 loops.
_SV_HI: dict[str, float] = {"PC130": 135.0, "PC131": 135.0, "AC140": 0.078}


@cache
def _reference() -> dict[str, Any]:
    text = (
        resources.files("opsynth.simulator") / "data" / "vam_plant" / "reference.json"
    ).read_text(encoding="utf-8")
    data: dict[str, Any] = json.loads(text)
    return data


def _display(unit: str) -> tuple[str, Scaling]:
    if unit not in _DISPLAY:
        raise RuntimeError(f"reference.json: no display unit for {unit!r}")
    return _DISPLAY[unit]


def _show(value: float | None, scaling: Scaling) -> float | None:
    if value is None:
        return None
    return float(scaling.to_display(value, P_ATM_PSIA))


def _span_ours(unit: str, value: float) -> tuple[float, float]:
    """A measurement span where no loop gives one (ours): levels and compositions 0-1,
    temperatures 0-200 degC (the reactor's 200 degC limit bounds the plant), pressures
    0-200 psia (as the App. 2 pressure loops), flows 0 to twice the normal value."""
    if unit in ("fraction of working level volume", "mol fraction"):
        return (0.0, 1.0)
    if unit == "degC":
        return (0.0, 200.0)
    if unit == "psia":
        return (0.0, 200.0)
    return (0.0, 2.0 * value if value > 0 else 1.0)


def _measurements(loops_by_pv: dict[str, dict[str, Any]]) -> list[Signal]:
    out = []
    for m in _reference()["measurements"]:
        tag, unit, value = m["tag"], m["unit"], float(m["value"])
        disp, sc = _display(unit)
        loop = loops_by_pv.get(tag)
        lo, hi = loop["cv_span"] if loop is not None else _span_ours(unit, value)
        level = unit == "fraction of working level volume"
        alarm_lo = _LEVEL_BAND[0] if level else _ALARM_LO.get(tag)
        alarm_hi = _LEVEL_BAND[1] if level else _ALARM_HI.get(tag)
        where = f"measurement {m['index']} (W2 Appendix 3, p.17)"
        out.append(
            Signal(
                tag,
                f"{m['description']} [{where}]",
                disp,
                SignalKind.MEASUREMENT,
                _show(float(lo), sc) or 0.0,
                _show(float(hi), sc) or 0.0,
                _show(value, sc) or 0.0,
                read=Location(Origin.TRANSMITTER, tag),
                scaling=sc,
                alarm_lo=_show(alarm_lo, sc),
                alarm_hi=_show(alarm_hi, sc),
                trip_hi=_show(_TRIP_HI.get(tag), sc),
            )
        )
    return out


def _loop_signals(mvs: dict[int, dict[str, Any]]) -> list[Signal]:
    out = []
    for loop in sorted(_reference()["control_loops"], key=lambda d: d["loop"]):
        ctrl, mv = loop["tag"], mvs[loop["mv_index"]]
        mv_unit, mv_sc = _display(mv["unit"])
        u_lo, u_hi = (float(v) for v in mv["range"])
        fixed = loop["type"] == "fixed"
        what = f"loop {loop['loop']}: {loop['controlled_variable']}"
        if fixed:
            sv_unit, sv_sc = mv_unit, mv_sc
            s_lo, s_hi, span_lo, span_hi = u_lo, u_hi, u_lo, u_hi
            sv_source = f"{SRC_APP1}; {SRC_RATE}"
            out.append(
                Signal(
                    f"{ctrl}.PV",
                    f"{what}, the flow {mv['tag']} delivers (fixed loop, W2 App. 2)",
                    mv_unit,
                    SignalKind.MEASUREMENT,
                    _show(u_lo, mv_sc) or 0.0,
                    _show(u_hi, mv_sc) or 0.0,
                    _show(float(mv["value"]), mv_sc) or 0.0,
                    read=Location(Origin.PROCESS, f"mv:{loop['mv_index'] - 1}"),
                    scaling=mv_sc,
                )
            )
            sv_normal = float(mv["value"])
        else:
            sv_unit, sv_sc = _display(loop["unit"])
            span_lo, span_hi = (float(v) for v in loop["cv_span"])
            s_lo, s_hi = span_lo, span_hi
            sv_source = f"{SRC_APP2}; {SRC_RATE}"
            if loop["unit"] == "fraction of working level volume":
                s_lo, s_hi = _LEVEL_BAND
                sv_source = f"W2 Control Requirements a) 4 (levels 10-90 %); {SRC_RATE}"
            if ctrl in _SV_HI:
                s_hi = _SV_HI[ctrl]
                sv_source = f"{SRC_APP2}, kept below the trip (ours); {SRC_RATE}"
            sv_normal = float(loop["w3s_check"]["setpoint"])
        span = float(sv_sc.to_display(span_hi, P_ATM_PSIA)) - float(
            sv_sc.to_display(span_lo, P_ATM_PSIA)
        )
        out.append(
            Signal(
                f"{ctrl}.SV",
                f"{what}, set value",
                sv_unit,
                SignalKind.SETPOINT,
                _show(span_lo, sv_sc) or 0.0,
                _show(span_hi, sv_sc) or 0.0,
                _show(sv_normal, sv_sc) or 0.0,
                read=Location(Origin.INPUT, f"{ctrl}.SV"),
                scaling=sv_sc,
                set_lo=_show(s_lo, sv_sc),
                set_hi=_show(s_hi, sv_sc),
                max_step=(0.10 if fixed else 0.05) * span,
                setting_source=sv_source,
                writes=f"{ctrl}.SV",
                controller=ctrl,
            )
        )
        mv_lo, mv_hi = _show(u_lo, mv_sc) or 0.0, _show(u_hi, mv_sc) or 0.0
        out.append(
            Signal(
                f"{ctrl}.MV",
                f"{ctrl} output = {mv['tag']}: {mv['description']} (MV {mv['index']})",
                mv_unit,
                SignalKind.OUTPUT,
                mv_lo,
                mv_hi,
                _show(float(mv["value"]), mv_sc) or 0.0,
                read=Location(Origin.INPUT, f"{ctrl}.MV"),
                scaling=mv_sc,
                set_lo=mv_lo,
                set_hi=mv_hi,
                max_step=0.10 * (mv_hi - mv_lo),
                setting_source=f"{SRC_APP1}; {SRC_RATE}",
                writes=f"{ctrl}.MV",
                controller=ctrl,
            )
        )
    return out


def _feed_section_tags(mvs: dict[int, dict[str, Any]]) -> list[Signal]:
    ref = {m["tag"]: m for m in _reference()["measurements"]}
    c2h4, hac = mvs[2], mvs[26]
    p, lvl = ref["PC131.PV"], ref["LC130.PV"]
    peak = next(
        float(v["value"])
        for v in _reference()["other_steady_values"]
        if v["description"].startswith("Peak reactor temperature")
    )
    return [
        Signal(
            "FI101.PV",
            "fresh C2H4 flow through PCV101 (as the feed section's FI101; MV 2 as delivered)",
            "kmol/h",
            SignalKind.MEASUREMENT,
            0.0,
            150.0,
            _show(float(c2h4["value"]), PER_MIN_TO_PER_H) or 0.0,
            read=Location(Origin.PROCESS, "fresh_c2h4"),
            scaling=PER_MIN_TO_PER_H,
        ),
        Signal(
            "FI130.PV",
            "HAc liquid flow to V130 through LCV130 (as the feed section's FI130; MV 26)",
            "kmol/h",
            SignalKind.MEASUREMENT,
            0.0,
            300.0,
            _show(float(hac["value"]), PER_MIN_TO_PER_H) or 0.0,
            read=Location(Origin.PROCESS, "mv:25"),
            scaling=PER_MIN_TO_PER_H,
        ),
        Signal(
            "V130.P",
            "true V130 pressure (PC131.PV with a healthy transmitter)",
            "MPaG",
            SignalKind.HIDDEN,
            0.0,
            _show(200.0, PSIA_TO_MPAG) or 0.0,
            _show(float(p["value"]), PSIA_TO_MPAG) or 0.0,
            read=Location(Origin.PROCESS, "true:PC131.PV"),
            scaling=PSIA_TO_MPAG,
        ),
        Signal(
            "V130.L",
            "true V130 level (LC130.PV with a healthy transmitter)",
            "%",
            SignalKind.HIDDEN,
            0.0,
            100.0,
            _show(float(lvl["value"]), FRACTION_TO_PERCENT) or 0.0,
            read=Location(Origin.PROCESS, "true:LC130.PV"),
            scaling=FRACTION_TO_PERCENT,
        ),
        Signal(
            "TI140.PEAK",
            "peak reactor tube temperature (hottest of the 10 sections; W2 limit 200 degC)",
            "degC",
            SignalKind.HIDDEN,
            0.0,
            250.0,
            peak,  # App. 3 has no peak; W2 p.2: the base case peaks 'below 162 degC'
            read=Location(Origin.PROCESS, "reactor_peak_temperature"),
            scaling=SAME_UNIT,
            trip_hi=_TRIP_HI["TI140.PEAK"],
        ),
    ]


def _build() -> tuple[Signal, ...]:
    ref = _reference()
    mvs = {m["index"]: m for m in ref["manipulated_variables"]}
    loops_by_pv = {d["pv_tag"]: d for d in ref["control_loops"] if d["pv_tag"]}
    sigs = _measurements(loops_by_pv) + _loop_signals(mvs) + _feed_section_tags(mvs)
    tags = [s.tag for s in sigs]
    if len(set(tags)) != len(tags):
        raise RuntimeError("vam signal table: duplicate tags")
    return tuple(sigs)


VAM_SIGNALS: tuple[Signal, ...] = _build()
"""The whole plant's signal table, in display order: measurements, loops, feed-section tags."""
SIGNALS_BY_TAG: dict[str, Signal] = {s.tag: s for s in VAM_SIGNALS}
SETTABLE_SIGNALS: tuple[Signal, ...] = tuple(s for s in VAM_SIGNALS if s.settable)

ALARM_LIMITS: tuple[AlarmLimit, ...] = tuple(
    AlarmLimit(s.tag, side, value)
    for s in VAM_SIGNALS
    for side, value in ((Side.LO, s.alarm_lo), (Side.HI, s.alarm_hi))
    if value is not None
)
"""Alarms, judged on what the operator reads (transmitter faults included)."""
TRIP_LIMITS: tuple[AlarmLimit, ...] = tuple(
    AlarmLimit(s.tag, Side.HI, s.trip_hi) for s in VAM_SIGNALS if s.trip_hi is not None
)
"""Interlocks, judged on the true process value behind the tag (``TRIP_SOURCE``)."""
