"""The operational CLI starts light (issue #13, item 8): what each quick command imports, a
closed pipe, clingo's messages in the log.

Start-up is measured by the modules a command imports (``sys.modules`` in a fresh
interpreter), not by wall time: torch, SQLAlchemy, gymnasium and scipy are never imported by
``status``, ``scenarios``, ``kb`` or ``plan``, and the simulator only once a command needs a
plant.
"""

import json
import logging
import os
import subprocess
import sys

import clingo

from opsynth.planner import make_request, plan
from opsynth.planner.solving import _clingo_logger
from opsynth.service.cli import COMMANDS, build_parser
from opsynth.service.cli.common import DEFAULT_PLANT
from opsynth.service.cli.scenarios import as_json
from opsynth.service.knowledge_bases import load_source
from opsynth.service.models import ScenarioPublic
from opsynth.simulator.plants import DEFAULT_PLANT as SIMULATOR_DEFAULT_PLANT
from opsynth.simulator.plants import get_plant

NEVER = ("torch", "sqlalchemy", "gymnasium", "scipy", "stable_baselines3", "fastapi", "uvicorn")
NOT_AT_START = (*NEVER, "numpy", "opsynth.simulator", "opsynth.planner", "clingo", "pydantic")

# One fresh interpreter: parse each quick command's arguments (the start), then run a few of
# them, printing the modules imported so far after each step.
PROBE = """
import contextlib, io, json, sys
from opsynth.service.cli import build_parser, main

def seen():
    return sorted(m for m in sys.modules if not m.startswith("_"))

steps = {}
for words in (["status", "x"], ["scenarios"], ["kb", "list"], ["plan", "--observe", "a=up"]):
    build_parser(words).parse_args(words)
    steps["start " + words[0]] = seen()
runs = (
    ["status", "x", "--url", "http://127.0.0.1:9"],
    ["scenarios", "--json"],
    ["kb", "schema"],
    ["plan", "--observe", "FI101.PV=up", "--observe", "PC130.PV=up", "--json"],
)
for words in runs:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        main(words)
    steps["run " + words[0]] = seen()
print(json.dumps(steps))
"""


def test_quick_commands_import_only_what_they_need(tmp_path):
    env = {**os.environ, "OPSYNTH_DATA_DIR": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, check=True
    )
    steps = json.loads(out.stdout)
    steps = {k: set(v) for k, v in steps.items()}

    def loaded(step, names):
        return sorted(n for n in names if n in steps[step])

    for command in ("status", "scenarios", "kb", "plan"):  # parsing the arguments: the start
        assert loaded(f"start {command}", NOT_AT_START) == [], command
    assert loaded("run status", (*NEVER, "numpy", "opsynth.simulator", "pydantic")) == []
    assert loaded("run scenarios", (*NEVER, "opsynth.planner", "opsynth.service.models")) == []
    assert "opsynth.simulator" in steps["run scenarios"]  # it lists a plant's scenarios
    assert loaded("run kb", NEVER) == [] and loaded("run plan", NEVER) == []
    assert "clingo" in steps["run plan"]


def test_a_closed_pipe_ends_the_process_quietly():
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before anything is written (`| head` done)
    code = "import sys; from opsynth.service.cli import main; sys.exit(main(['kb', 'schema']))"
    try:
        done = subprocess.run(
            [sys.executable, "-c", code], stdout=write_end, stderr=subprocess.PIPE, text=True
        )
    finally:
        os.close(write_end)
    assert (done.returncode, done.stderr) == (141, "")


def test_the_parser_lists_every_command_with_its_modules_own_help():
    full = build_parser(None)
    (sub,) = [a for a in full._actions if a.dest == "command"]
    shown = {c.dest: c.help for c in sub._choices_actions}
    assert shown == {name: help_line for name, (_module, help_line) in COMMANDS.items()}
    assert DEFAULT_PLANT == SIMULATOR_DEFAULT_PLANT


def test_scenarios_json_is_the_api_shape():
    for plant_id in ("vam-feed-section", "vam-plant"):
        plant = get_plant(plant_id)
        for scenario in plant.scenarios.values():
            assert as_json(scenario, plant) == ScenarioPublic.of(scenario, plant).model_dump()


def test_clingo_messages_reach_the_log(caplog):
    kb = load_source("vam-feed")
    with caplog.at_level(logging.DEBUG, logger="opsynth.planner.solving"):
        plan(make_request(kb, {"FI101.PV": "up", "PC130.PV": "up"}, ["PC130.PV"]))
        _clingo_logger(clingo.MessageCode.OperationUndefined, "info: operation undefined:\n  1/0")
    records = [r for r in caplog.records if r.name == "opsynth.planner.solving"]
    expected = [r for r in records if "AtomUndefined" in r.getMessage()]
    assert expected and all(r.levelno == logging.DEBUG for r in expected)  # facts come later
    (warning,) = [r for r in records if r.levelno == logging.WARNING]
    assert warning.getMessage() == "clingo OperationUndefined: info: operation undefined: 1/0"
