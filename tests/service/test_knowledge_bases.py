"""The knowledge-base repository: resolve, load (one tag rule), list, upload, documents."""

import json
import os
import shutil
import sys
import textwrap
from pathlib import Path

import pytest

from opsynth.knowledge import KnowledgeError
from opsynth.service.cli import main as cli
from opsynth.service.errors import InvalidInputError, LintFailedError, PipelineError, TooLargeError
from opsynth.service.knowledge_bases import (
    BrokenKnowledgeBaseError,
    KnowledgeBaseExistsError,
    KnowledgeBaseRepository,
    UnknownDocumentError,
    UnknownKnowledgeBaseError,
    UnknownSimulatorError,
    UploadLimits,
    known_tags_for,
    lint_source,
    load_source,
)
from opsynth.service.pipeline import load_base
from opsynth.service.settings import get_settings
from opsynth.simulator.signals import SIGNALS_BY_TAG

VAM = Path(__file__).resolve().parents[2] / "knowledge" / "bases" / "vam-feed"


@pytest.fixture
def repo(tmp_path: Path) -> KnowledgeBaseRepository:
    return KnowledgeBaseRepository(tmp_path / "knowledge-bases")


def test_bundled_base_resolves_loads_and_lists(repo: KnowledgeBaseRepository) -> None:
    assert repo.resolve("vam-feed") == VAM / "base.yaml"
    kb = repo.load("vam-feed")
    assert kb.name == "vam-feed" and len(kb.rules) >= 25
    info, whole = repo.list()  # the bundled bases, by id
    assert (info.id, info.origin, info.rules) == ("vam-feed", "bundled", len(kb.rules))
    assert info.paired_simulator == "vam-feed-section"
    assert (whole.id, whole.origin, whole.paired_simulator) == ("vam-plant", "bundled", "vam-plant")


@pytest.mark.parametrize("name", ["nope", "../vam-feed", "vam-feed/../vam-feed", "", "VAM-FEED"])
def test_unknown_names_are_refused_listing_the_known(
    repo: KnowledgeBaseRepository, name: str
) -> None:
    with pytest.raises(UnknownKnowledgeBaseError, match="known: vam-feed"):
        repo.resolve(name)


def test_upload_stores_lists_and_serves_documents(repo: KnowledgeBaseRepository, vam_files) -> None:
    info = repo.upload("vam-copy", vam_files())
    assert (info.id, info.origin, info.title) == (
        "vam-copy",
        "uploaded",
        repo.load("vam-feed").title,
    )
    assert [i.id for i in repo.list()] == ["vam-feed", "vam-plant", "vam-copy"]
    assert repo.origin("vam-copy") == "uploaded"
    kb, doc = repo.document("vam-copy", "manual")
    assert doc.id == "manual" and doc.sections and kb.name == "vam-feed"
    with pytest.raises(UnknownDocumentError, match="known: manual, seed"):
        repo.document("vam-copy", "nope")
    assert not [p for p in repo.knowledge_dir.iterdir() if p.name.startswith(".")]  # no staging


@pytest.mark.parametrize("taken", ["vam-feed", "vam-copy"])
def test_a_taken_id_is_a_conflict(repo: KnowledgeBaseRepository, taken: str, vam_files) -> None:
    repo.upload("vam-copy", vam_files())
    with pytest.raises(KnowledgeBaseExistsError, match="exists already"):
        repo.upload(taken, vam_files())


def test_lint_problems_name_the_file_relative_to_the_base(
    repo: KnowledgeBaseRepository, vam_files
) -> None:
    with pytest.raises(LintFailedError) as caught:
        repo.upload("vam-broken", vam_files(**{"{tag: FI101.PV": "{tag: FI999.PV"}))
    issue = next(i for i in caught.value.issues if "FI999.PV" in i.message)
    assert issue.file == "base.yaml" and issue.line == 93 and issue.code == "not-in-simulator"
    assert "vam-broken" not in repo.names()
    assert not list(repo.knowledge_dir.iterdir())  # the staging folder is gone


def test_an_upload_must_name_its_simulator(repo: KnowledgeBaseRepository, vam_files) -> None:
    with pytest.raises(LintFailedError) as caught:
        repo.upload("unpaired", vam_files(**{"paired_simulator: vam-feed-section\n": ""}))
    assert [i.code for i in caught.value.issues] == ["not-paired"]


@pytest.mark.parametrize(
    ("base_id", "files", "loc"),
    [
        ("Bad Id", {"base.yaml": "x"}, ("body", "id")),
        ("a", {"docs/x.md": "x"}, ("body", "files")),
        ("a", {"base.yaml": "x", "../x.md": "y"}, ("body", "files", "../x.md")),
        ("a", {"base.yaml": "x", "x.txt": "y"}, ("body", "files", "x.txt")),
    ],
)
def test_bad_uploads_name_the_field(
    repo: KnowledgeBaseRepository, base_id: str, files: dict[str, str], loc: tuple[str, ...]
) -> None:
    with pytest.raises(InvalidInputError) as caught:
        repo.upload(base_id, files)
    assert caught.value.loc == loc


def test_size_limits_are_too_large(repo: KnowledgeBaseRepository) -> None:
    MAX_FILES = UploadLimits().files
    many = {"base.yaml": "x", **{f"d{i}.md": "y" for i in range(MAX_FILES)}}
    with pytest.raises(TooLargeError, match=f"at most {MAX_FILES} files"):
        repo.upload("many", many)
    with pytest.raises(TooLargeError, match=r"files\['big.md'\]"):
        repo.upload("big", {"base.yaml": "x", "big.md": "y" * 2_000_001})


def test_loads_are_cached_until_a_file_changes(repo: KnowledgeBaseRepository, vam_files) -> None:
    repo.upload("vam-copy", vam_files())
    first = repo.load("vam-copy")
    assert repo.load("vam-copy") is first
    manual = repo.knowledge_dir / "vam-copy" / "docs" / "operating-manual.md"
    st = manual.stat()
    os.utime(manual, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    again = repo.load("vam-copy")
    assert again is not first and again.rules == first.rules


def test_a_stored_base_that_no_longer_loads_is_not_served(
    repo: KnowledgeBaseRepository, vam_files
) -> None:
    repo.upload("vam-copy", vam_files())
    (repo.knowledge_dir / "vam-copy" / "base.yaml").write_text("format_version: 1\n")
    with pytest.raises(BrokenKnowledgeBaseError, match="knowledge base 'vam-copy'"):
        repo.load("vam-copy")
    assert [i.id for i in repo.list()] == ["vam-feed", "vam-plant"]
    with pytest.raises(PipelineError, match="knowledge base 'vam-copy'"):
        load_base("vam-copy", repo.knowledge_dir)  # the pipeline goes through the repository


def test_the_pipeline_names_the_known_bases(tmp_path: Path) -> None:
    with pytest.raises(PipelineError, match="unknown knowledge base 'nope'; known: vam-feed"):
        load_base("nope", tmp_path)


TANK = Path(__file__).resolve().parents[1] / "planner" / "data" / "tank"


def write_base(folder: Path, paired: str | None) -> Path:
    """The planner tests' tank base (tags FI1.PV, LC1.PV, ...: none is the simulator's),
    paired with ``paired`` if given."""
    shutil.copytree(TANK, folder)
    if paired:
        path = folder / "base.yaml"
        text = path.read_text()
        path.write_text(text.replace("planner:", f"paired_simulator: {paired}\nplanner:", 1))
    return folder


def test_one_tag_rule_the_paired_simulators_signal_table(tmp_path: Path) -> None:
    assert known_tags_for(VAM) == frozenset(SIGNALS_BY_TAG)
    planner_only = write_base(tmp_path / "free", None)
    assert known_tags_for(planner_only) is None
    assert load_source(planner_only).name == "tank" and lint_source(planner_only) == ()
    paired = write_base(tmp_path / "paired", "vam-feed-section")
    assert "not-in-simulator" in {i.code for i in lint_source(paired)}
    with pytest.raises(KnowledgeError, match="not-in-simulator"):
        load_source(paired)
    elsewhere = write_base(tmp_path / "other", "some-other-plant")
    with pytest.raises(UnknownSimulatorError, match="known: vam-feed-section"):
        known_tags_for(elsewhere)
    assert [i.code for i in lint_source(elsewhere)] == ["unknown-simulator"]


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """OPSYNTH_DATA_DIR pointed at a temp dir for the CLI (settings re-read)."""
    monkeypatch.setenv("OPSYNTH_DATA_DIR", str(tmp_path))
    get_settings.cache_clear()
    yield tmp_path
    get_settings.cache_clear()


def test_the_cli_finds_uploaded_bases_by_id(data_dir: Path, capsys, vam_files) -> None:
    repo = KnowledgeBaseRepository(get_settings().knowledge_dir)
    repo.upload("vam-copy", vam_files())
    assert repo.source("vam-copy") == repo.knowledge_dir / "vam-copy" / "base.yaml"
    assert repo.source("./some/dir") == "./some/dir"  # not an id it serves: a path
    assert cli(["kb", "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [(r["name"], r["origin"]) for r in rows] == [
        ("vam-feed", "bundled"),
        ("vam-plant", "bundled"),
        ("vam-copy", "uploaded"),
    ]
    assert cli(["kb", "lint", "vam-copy"]) == 0
    assert capsys.readouterr().out.strip() == "vam-copy: ok"
    args = ["plan", "--kb", "vam-copy", "--observe", "FI101.PV=up", "--observe", "PC130.PV=up"]
    assert cli([*args, "--goal", "PC130.PV=normal", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["manipulations"]


def test_bad_settings_are_one_line_not_a_traceback(data_dir: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("OPSYNTH_WORKERS", "many")
    get_settings.cache_clear()
    assert cli(["kb", "list"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("opsynth kb: error: bad settings:") and "workers" in err


TANK_PLANT = """
    from dataclasses import dataclass, replace
    from opsynth.simulator.feed_plant import FeedSectionDefinition
    from opsynth.simulator.signals import FEED_SECTION_SIGNALS

    TAGS = ("FC1.MV", "FC1.SV", "FI1.PV", "FI2.PV", "LC1.MV", "LC1.PV", "LC1.SV")

    @dataclass(frozen=True)
    class Tank(FeedSectionDefinition):
        id: str = "toy-tank"

        @property
        def signals(self):
            return tuple(replace(FEED_SECTION_SIGNALS[0], tag=t) for t in TAGS)

    TANK = Tank()
"""


def test_a_plugged_in_plant_pairs_a_base_with_its_own_signal_table(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The tag rule asks the plant registry: a plant package on the path (a dist-info with an
    ``opsynth.plants`` entry point) makes the tank base's tags known."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "toy_tank_plant.py").write_text(textwrap.dedent(TANK_PLANT))
    info = site / "toy_tank_plant-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy_tank_plant\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[opsynth.plants]\ntoy-tank = toy_tank_plant:TANK\ntoy-broken = toy_tank_plant:NOPE\n"
    )
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delitem(sys.modules, "toy_tank_plant", raising=False)
    paired = write_base(tmp_path / "tank", "toy-tank")
    assert "FI1.PV" in (known_tags_for(paired) or ())
    assert lint_source(paired) == () and load_source(paired).name == "tank"
    broken = write_base(tmp_path / "broken", "toy-broken")
    with pytest.raises(UnknownSimulatorError, match="'toy-broken' does not load"):
        known_tags_for(broken)
