"""docs/agent.md's SAC example runs as written (with a tiny budget), so the doc cannot rot."""

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "agent.md"


def example(name: str) -> str:
    """The python block that follows ``<!-- example: name -->`` in docs/agent.md."""
    text = DOC.read_text("utf-8")
    found = re.search(rf"<!-- example: {name} -->\n```python\n(.*?)\n```", text, re.S)
    assert found, f"no example {name!r} in {DOC}"
    return found.group(1)


def patched(code: str, **constants: str) -> str:
    """``code`` with each ``NAME = ...`` line's value replaced (each must occur once)."""
    for name, value in constants.items():
        code, count = re.subn(rf"^{name} = .*$", f"{name} = {value}", code, flags=re.M)
        assert count == 1, f"{name} = ... must appear once in the example"
    return code


@pytest.mark.slow
def test_the_sac_example_trains_and_saves(tmp_path, monkeypatch):
    code = patched(example("sac"), TIMESTEPS="256", NET_ARCH="[16]")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, f"{DOC}:sac", "exec"), namespace)
    model = namespace["model"]
    assert model.num_timesteps == 256
    assert model.policy.actor.latent_pi[0].out_features == 16
    assert (tmp_path / "sac-mal03-step.zip").is_file()
    assert model.replay_buffer.size() == 256 // 16  # 16 sub-envs per buffer row
    assert model._n_updates > 0  # past learning_starts: SAC did update on the batches
