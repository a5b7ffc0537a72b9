"""The whole-plant reference data (simulator/data/vam_plant/*.json) is complete and traceable."""

from __future__ import annotations

import json
from collections.abc import Iterator
from importlib.resources import files
from typing import Any

import pytest

DATA = files("opsynth.simulator").joinpath("data", "vam_plant")
FILES = ("reference.json", "components.json", "disturbances.json")


def _load(name: str) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(DATA.joinpath(name).read_text(encoding="utf-8"))
    return data


def _valued(node: Any, path: str, source: Any = None) -> Iterator[tuple[str, dict[str, Any], Any]]:
    """Every dict holding a ``value``, with the nearest ``source`` at or above it."""
    if isinstance(node, dict):
        source = node.get("source", source)
        if "value" in node:
            yield path, node, source
        for key, child in node.items():
            if key != "source":
                yield from _valued(child, f"{path}.{key}", source)
    elif isinstance(node, list):
        for i, child in enumerate(node):
            yield from _valued(child, f"{path}[{i}]", source)


def _sources_in(node: Any) -> Iterator[dict[str, Any]]:
    """Every source reference (``source``, ``also``, ``w1_source``, ...) in the tree."""
    if isinstance(node, dict):
        for key, child in node.items():
            if key == "sources":
                continue
            if (key == "source" or key.endswith("_source") or key == "also") and isinstance(
                child, dict | list
            ):
                yield from [child] if isinstance(child, dict) else child
            yield from _sources_in(child)
    elif isinstance(node, list):
        for child in node:
            yield from _sources_in(child)


# The lists whose every item is one sourced entry with a unit.
ENTRY_LISTS = {
    "reference.json": (
        "manipulated_variables",
        "control_loops",
        "measurements",
        "stream_compositions",
        "analysers",
        "other_steady_values",
    ),
    "components.json": ("equipment",),
    "disturbances.json": ("disturbances",),
}


@pytest.mark.parametrize("name", FILES)
def test_every_entry_and_every_value_has_a_unit_and_a_source(name: str) -> None:
    doc = _load(name)
    entries = [
        (f"{section}[{i}]", item, item.get("source"))
        for section in ENTRY_LISTS[name]
        for i, item in enumerate(doc[section])
    ]
    assert len(entries) > 10, name
    found = entries + list(_valued(doc, name))
    for path, entry, source in found:
        assert isinstance(entry.get("unit"), str) and entry["unit"], f"{path}: no unit"
        assert source, f"{path}: no source"


@pytest.mark.parametrize("name", FILES)
def test_every_source_names_a_listed_document_and_a_place(name: str) -> None:
    doc = _load(name)
    listed = {s["id"] for s in doc["sources"]}
    refs = list(_sources_in(doc))
    assert refs
    for ref in refs:
        assert ref["document"] in listed, ref
        assert ref["where"], ref
        if ref["document"] in {"W1", "W2"}:
            assert "page" in ref, f"a PDF citation needs its page: {ref}"


def test_appendix_1_has_the_26_manipulated_variables_in_order() -> None:
    mvs = _load("reference.json")["manipulated_variables"]
    assert [mv["index"] for mv in mvs] == list(range(1, 27))
    for mv in mvs:
        lo, hi = mv["range"]
        assert lo <= mv["value"] <= hi, mv["tag"]
        # Appendix 1 rounds the code's steady state to 5 significant figures.
        assert mv["value"] == pytest.approx(mv["w3_value"], rel=5e-4), mv["tag"]


def test_appendix_2_and_3_are_complete() -> None:
    ref = _load("reference.json")
    assert [loop["loop"] for loop in ref["control_loops"]] == list(range(1, 27))
    assert [m["index"] for m in ref["measurements"]] == list(range(1, 44))
    by_mv = {mv["index"]: mv["tag"] for mv in ref["manipulated_variables"]}
    meas = {m["tag"] for m in ref["measurements"]}
    manipulated = [loop["mv_index"] for loop in ref["control_loops"]]
    assert sorted(manipulated) == list(range(1, 27)), "each MV is manipulated by one loop"
    for loop in ref["control_loops"]:
        assert loop["mv_tag"] == by_mv[loop["mv_index"]]
        if loop["type"] == "fixed":
            assert loop["kc"] is None and loop["pv_tag"] is None
            continue
        assert loop["pv_tag"] in meas, loop["tag"]
        assert loop["kc"] > 0 and loop["action"] in {"reverse", "direct"}
        assert (loop["ti"] is None) == (loop["type"] == "P"), loop["tag"]
        lo, hi = loop["cv_span"]
        assert lo <= loop["setpoint"] <= hi, loop["tag"]


def test_analyser_loops_carry_the_10_minute_dead_time_and_sampling() -> None:
    loops = {loop["tag"]: loop for loop in _load("reference.json")["control_loops"]}
    for tag in ("AC190", "AC191", "AC200"):
        assert loops[tag]["transmitter"]["dead_time"]["value"] == 10
        assert loops[tag]["controller_sampling"]["value"] == 10
    assert loops["AC140"]["transmitter"]["dead_time"]["value"] == 0  # the O2 analyser


def test_stream_compositions_sum_to_one() -> None:
    streams = _load("reference.json")["stream_compositions"]
    assert {s["stream"] for s in streams} == {
        "organic_product",
        "column_bottom",
        "gas_recycle",
        "reactor_feed",
    }
    for s in streams:
        assert sum(s["composition"].values()) == pytest.approx(1.0, abs=1e-3), s["stream"]


def test_tags_are_unique_and_the_seed_tags_keep_their_place() -> None:
    ref = _load("reference.json")
    tags = (
        [mv["tag"] for mv in ref["manipulated_variables"]]
        + [loop["tag"] for loop in ref["control_loops"]]
        + [m["tag"] for m in ref["measurements"]]
    )
    duplicates = sorted({t for t in tags if tags.count(t) > 1})
    assert not duplicates, duplicates
    mv = {m["index"]: m for m in ref["manipulated_variables"]}
    assert mv[2]["tag"] == "PCV101" and mv[2]["flow_tag"] == "FI101.PV"
    assert mv[26]["tag"] == "LCV130" and mv[26]["flow_tag"] == "FI130.PV"
    loops = {loop["tag"]: loop for loop in ref["control_loops"]}
    assert loops["PC130"]["mv_index"] == 2  # gas-loop pressure by the fresh C2H4
    assert loops["LC130"]["pv_tag"] == "LC130.PV"
    meas = {m["tag"]: m for m in ref["measurements"]}
    assert meas["TI130.PV"]["value"] == pytest.approx(119.145)


def test_components_have_the_full_property_set() -> None:
    comp = _load("components.json")
    ids = [c["id"] for c in comp["components"]]
    assert ids == ["O2", "CO2", "C2H4", "C2H6", "VAc", "H2O", "HAc"]
    assert comp["wilson"]["order"] == ids
    aij = comp["wilson"]["a_ij"]["value"]
    assert len(aij) == 7 and all(len(row) == 7 for row in aij)
    for c in comp["components"]:
        for key in (
            "molecular_weight",
            "liquid_density",
            "heat_of_vaporisation",
            "liquid_heat_capacity",
            "vapour_heat_capacity",
            "antoine",
            "wilson_molar_volume",
        ):
            assert key in c, (c["id"], key)
    # W2 p.4 takes 3-decimal molecular weights so that the reactions conserve mass; W3's
    # values leave 0.008 (r1) and 0.016 (r2) kg/kmol, ~1e-4 of the reactants' mass.
    mw = [c["molecular_weight"]["value"] for c in comp["components"]]
    for nu in (comp["kinetics"]["nu_r1"]["value"], comp["kinetics"]["nu_r2"]["value"]):
        reactants = -sum(n * m for n, m in zip(nu, mw, strict=True) if n < 0)
        imbalance = sum(n * m for n, m in zip(nu, mw, strict=True))
        assert abs(imbalance) < 2e-4 * reactants


def test_disturbances_cover_the_test_script_menu() -> None:
    dist = _load("disturbances.json")
    ids = {d["id"] for d in dist["disturbances"]}
    assert len(ids) == len(dist["disturbances"])
    menu = dist["menus"]["test_script"]["ids"]
    assert set(menu) == {str(i) for i in range(9)}
    assert {v for k, v in menu.items() if k != "0"} <= ids
    assert set(dist["menus"]["c_model"]["ids"].values()) <= ids
    for d in dist["disturbances"]:
        assert d["responding_loops_basis"] in {"source", "ours", "source and ours"}
        assert d["operator_description"]
