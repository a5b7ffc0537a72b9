"""The plant protocol and the plant registry (entry-point group ``opsynth.plants``)."""

import json
import sys
import textwrap

import numpy as np
import pytest

from opsynth.service.cli import main
from opsynth.simulator import Malfunction, MalfunctionKind, Plant
from opsynth.simulator.feed_plant import FEED_SECTION
from opsynth.simulator.plants import (
    DEFAULT_PLANT,
    ENTRY_POINT_GROUP,
    PlantDefinition,
    PlantError,
    RunningPlant,
    SnapshotLike,
    available_plants,
    get_plant,
    resolve_plant,
)
from opsynth.simulator.signals import SIGNALS_BY_TAG


def _drive(definition: PlantDefinition) -> dict[str, np.ndarray]:
    """A MAL03 run with a manual PC130 output step, written against the protocol only."""
    scenario = definition.scenario(definition.default_scenario)
    plant = definition.plant(2, scenario.malfunctions({"magnitude": 1.2}))
    assert isinstance(plant, RunningPlant)
    assert plant.n == 2 and plant.t == 0.0 and plant.state.shape[0] == 2
    plant.advance(2.0)
    assert plant.t == pytest.approx(2.0)
    controller = definition.controllers[0]
    plant.set_mode(controller.id, "MAN", plants=[1])
    assert plant.mode(controller.id).tolist() == ["AUTO", "MAN"]
    assert controller.mv is not None
    plant.set(controller.mv, 20.0, plants=[1])
    snap = plant.snapshot()
    assert isinstance(snap, SnapshotLike) and snap.n == 2 and snap.t == pytest.approx(2.0)
    plant.advance(3 * plant.dt)
    after = plant.read([definition.reward_tag])
    plant.restore(snap)
    plant.advance(3 * plant.dt)
    again = plant.read([definition.reward_tag])
    np.testing.assert_array_equal(after[definition.reward_tag], again[definition.reward_tag])
    plant.advance(5.0)
    assert plant.alarms() == plant.alarms() and isinstance(plant.trips(), tuple)
    readings = plant.read()
    plant.set_malfunctions((), plants=[0])
    assert plant.malfunctions[0] == () and len(plant.malfunctions[1]) == 1
    return readings


def test_the_feed_section_is_a_plant_definition_and_its_plant_a_running_plant():
    assert isinstance(FEED_SECTION, PlantDefinition)
    assert isinstance(Plant(1), RunningPlant)
    assert not isinstance(object(), PlantDefinition)
    assert not isinstance(FEED_SECTION, RunningPlant)


def test_the_protocol_drives_the_feed_section_exactly_as_plant_does():
    through_protocol = _drive(get_plant("vam-feed-section"))
    # the same run on Plant directly
    plant = Plant(2, [Malfunction(MalfunctionKind.SUPPLY_PRESSURE, 1.2)])
    plant.advance(2.0)
    plant.set_mode("PC130", "MAN", plants=[1])
    plant.set("PC130.MV", 20.0, plants=[1])
    plant.advance(0.75 + 5.0)
    direct = plant.read()
    assert through_protocol.keys() == direct.keys()
    for tag in direct:
        np.testing.assert_array_equal(through_protocol[tag], direct[tag])
    # row 1 was driven by hand: the runs differ from a PID-alone row
    assert through_protocol["PC130.MV"][0] != through_protocol["PC130.MV"][1]


def test_the_definition_describes_the_plant_from_its_tables():
    d = FEED_SECTION
    assert d.id == DEFAULT_PLANT and d.default_scenario in d.scenarios
    assert [s.tag for s in d.signals] == list(SIGNALS_BY_TAG)
    assert {s.tag for s in d.settable()} == {
        "PC130.SV",
        "PC130.MV",
        "LC130.SV",
        "LC130.MV",
        "HV130.MV",
    }
    assert all(s.set_lo is not None and s.max_step is not None for s in d.settable())
    assert [(c.id, c.sv, c.mv) for c in d.controllers] == [
        ("PC130", "PC130.SV", "PC130.MV"),
        ("LC130", "LC130.SV", "LC130.MV"),
    ]
    hooks = {h.kind: h for h in d.malfunction_hooks}
    assert hooks["valve_stuck"].elements == ("PCV101", "LCV130")
    assert "FI101.PV" in hooks["sensor_bias"].elements and hooks["supply_pressure"].elements == ()
    assert all("start_min" in {p.name for p in s.params} for s in d.scenarios.values())
    assert set(d.overview_tags) <= set(SIGNALS_BY_TAG)
    with pytest.raises(KeyError, match=r"valid tags: PC130\.PV"):
        d.signal("XX.PV")


def test_set_malfunctions_starts_a_malfunction_on_one_row_only():
    plant = Plant(2)
    plant.advance(1.0)
    plant.set_malfunctions(
        [Malfunction(MalfunctionKind.SUPPLY_PRESSURE, 1.2, onset_min=1.0)], plants=[1]
    )
    plant.advance(5.0)
    fi = plant.read(["FI101.PV"])["FI101.PV"]
    assert fi[0] == pytest.approx(50.1, abs=0.05) and fi[1] > 52.0
    with pytest.raises(IndexError):
        plant.set_malfunctions((), plants=[2])
    with pytest.raises(ValueError, match="2 malfunction lists for 1 plants"):
        plant.set_malfunctions([(), ()], plants=[0])


def test_unknown_plant_lists_the_known_ids():
    assert DEFAULT_PLANT in available_plants()
    with pytest.raises(PlantError, match=r"unknown plant 'nope'; known plants: .*vam-feed-section"):
        get_plant("nope")
    assert resolve_plant(None) is get_plant(DEFAULT_PLANT)
    assert resolve_plant(FEED_SECTION) is FEED_SECTION


# ----- the plug-in path, for real: a distribution on sys.path with an entry_points.txt ---------
def _install(tmp_path, dist: str, module: str, entry_points: str, source: str) -> None:
    (tmp_path / f"{module}.py").write_text(textwrap.dedent(source))
    info = tmp_path / f"{dist}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\n{entry_points}\n")


@pytest.fixture
def site(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for name in [m for m in sys.modules if m.startswith("toy_plant")]:
        del sys.modules[name]


TOY = """
    from dataclasses import dataclass
    from opsynth.simulator.feed_plant import FeedSectionDefinition

    @dataclass(frozen=True)
    class Toy(FeedSectionDefinition):
        id: str = "toy-plant"
        title: str = "A toy plant (the feed section under another name)"

    TOY = Toy()

    def make():
        return Toy()

    NOT_A_PLANT = 42
"""


def test_a_plant_package_on_the_path_is_found_by_id(site):
    _install(site, "toy_plant_pkg", "toy_plant", "toy-plant = toy_plant:TOY", TOY)
    assert "toy-plant" in available_plants() and DEFAULT_PLANT in available_plants()
    toy = get_plant("toy-plant")
    assert isinstance(toy, PlantDefinition)
    assert toy.title.startswith("A toy plant")
    assert type(toy).__module__ == "toy_plant"
    plant = toy.plant(1, toy.scenario("mal03").malfunctions())
    plant.advance(1.0)
    assert plant.read(["FI101.PV"])["FI101.PV"][0] > 55.0


def test_a_factory_entry_point_is_called(site):
    _install(site, "toy_plant_factory", "toy_plant", "toy-plant = toy_plant:make", TOY)
    assert get_plant("toy-plant").id == "toy-plant"


def test_a_plant_package_that_is_not_a_plant_is_a_clear_error(site):
    _install(
        site,
        "toy_plant_bad",
        "toy_plant",
        "toy-number = toy_plant:NOT_A_PLANT\ntoy-missing = toy_plant:NOWHERE\n"
        "toy-wrong-id = toy_plant:TOY",
        TOY,
    )
    with pytest.raises(PlantError, match=r"toy-number.*package toy_plant_bad.*not a plant"):
        get_plant("toy-number")
    with pytest.raises(PlantError, match=r"toy-missing.*does not load: AttributeError"):
        get_plant("toy-missing")
    with pytest.raises(PlantError, match="defines a plant with the id 'toy-plant'"):
        get_plant("toy-wrong-id")
    assert get_plant(DEFAULT_PLANT) is FEED_SECTION


def test_an_id_two_packages_declare_differently_is_ambiguous(site):
    _install(site, "toy_plant_a", "toy_plant", "toy-plant = toy_plant:TOY", TOY)
    (site / "other").mkdir()
    _install(
        site / "other",
        "toy_plant_b",
        "toy_plant_b",
        "toy-plant = toy_plant_b:TOY",
        TOY,
    )
    sys.path.insert(0, str(site / "other"))
    try:
        with pytest.raises(PlantError, match="declared more than once"):
            get_plant("toy-plant")
    finally:
        sys.path.remove(str(site / "other"))


# ----- the command line ---------------------------------------------------------------------
def test_opsynth_plants_lists_the_feed_section_and_a_plugged_in_plant(site, capsys):
    _install(
        site,
        "toy_plant_cli",
        "toy_plant",
        "toy-plant = toy_plant:TOY\ntoy-bad = toy_plant:NOWHERE",
        TOY,
    )
    assert main(["plants", "--json"]) == 0
    out = {p["id"]: p for p in json.loads(capsys.readouterr().out)}
    feed = out["vam-feed-section"]
    assert feed["package"] == "opsynth" and feed["default_scenario"] == "mal03"
    assert "mal03" in feed["scenarios"] and feed["controllers"] == ["PC130", "LC130"]
    assert out["toy-plant"]["package"] == "toy_plant_cli"
    assert "does not load" in out["toy-bad"]["error"]
    assert main(["plants"]) == 0
    table = capsys.readouterr().out
    assert table.startswith("id ") and "vam-feed-section" in table and "toy-plant" in table


def test_plant_option_picks_the_plugged_in_plant(site, capsys):
    _install(site, "toy_plant_opt", "toy_plant", "toy-plant = toy_plant:TOY", TOY)
    assert (
        main(
            ["simulate", "--plant", "toy-plant", "--scenario", "mal03", "--minutes", "2", "--json"]
        )
        == 0
    )
    toy = json.loads(capsys.readouterr().out)
    assert main(["simulate", "--scenario", "mal03", "--minutes", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == toy  # the toy is the feed section renamed
    assert main(["scenarios", "--plant", "toy-plant", "--json"]) == 0
    assert "mal03" in {s["name"] for s in json.loads(capsys.readouterr().out)}


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--scenario", "mal03"],
        ["scenarios"],
        ["bench", "simulator"],
    ],
)
def test_an_unknown_plant_is_one_clear_line_naming_the_option(capsys, argv):
    assert main([*argv, "--plant", "nope", "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "--plant 'nope': unknown plant 'nope'; known plants: vam-feed-section" in captured.err
    assert "Traceback" not in captured.err


def test_feed_section_only_benchmarks_refuse_another_plant(site, capsys):
    _install(site, "toy_plant_bench", "toy_plant", "toy-plant = toy_plant:TOY", TOY)
    assert main(["bench", "mal03", "--plant", "toy-plant"]) == 2
    assert "runs on vam-feed-section only" in capsys.readouterr().err
