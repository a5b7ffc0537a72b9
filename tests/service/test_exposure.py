"""Exposure: the Host header is checked (DNS rebinding), tokens are secrets with names."""

import pytest
from fastapi.testclient import TestClient

from opsynth.service.api.main import create_app
from opsynth.service.api.middleware import host_allowed, host_of
from opsynth.service.settings import LOOPBACK_HOSTS, Settings


@pytest.mark.parametrize(
    ("header", "host"),
    [
        ("localhost:8000", "localhost"),
        ("127.0.0.1", "127.0.0.1"),
        ("[::1]:8000", "::1"),
        ("[::1]", "::1"),
        ("Plant.Example.COM", "plant.example.com"),
        ("", None),
        ("a:b", None),
        ("[::1", None),
        ("[::1]x", None),
    ],
)
def test_host_headers_are_parsed_without_their_port(header, host):
    assert host_of(header) == host


def test_allowed_hosts_match_names_subdomains_or_anything():
    assert host_allowed("::1", LOOPBACK_HOSTS)
    assert not host_allowed("evil.example", LOOPBACK_HOSTS)
    assert host_allowed("a.plant.example", ["*.plant.example"])
    assert not host_allowed("plant.example.evil", ["*.plant.example"])
    assert host_allowed("anything", ["*"])


def test_by_default_only_loopback_names_are_answered(tmp_path, monkeypatch):
    monkeypatch.delenv("OPSYNTH_ALLOWED_HOSTS", raising=False)
    settings = Settings(data_dir=tmp_path, start_method="spawn")
    assert settings.allowed_hosts == list(LOOPBACK_HOSTS)
    with TestClient(create_app(settings), base_url="http://127.0.0.1:8000") as client:
        assert client.get("/health/live").status_code == 200
        assert client.get("/health/live", headers={"host": "[::1]:8000"}).status_code == 200
        # a page of another site whose name was rebound to 127.0.0.1
        r = client.get("/procedures", headers={"host": "attacker.example:8000"})
        assert r.status_code == 400
        detail = r.json()["detail"]
        assert "'attacker.example:8000' is not an allowed host" in detail
        assert "OPSYNTH_ALLOWED_HOSTS" in detail
        assert len(client.get("/", headers={"host": "x" * 10_000}).json()["detail"]) < 300


def test_named_tokens_are_secrets_and_any_one_is_accepted(tmp_path, monkeypatch):
    monkeypatch.setenv("OPSYNTH_API_TOKENS", '{"ops": "t-ops", "ci": "t-ci"}')
    settings = Settings(data_dir=tmp_path, start_method="spawn", api_token="t-default")
    assert "t-ops" not in repr(settings) and "t-default" not in repr(settings)
    assert settings.tokens == {"ops": "t-ops", "ci": "t-ci", "default": "t-default"}
    with TestClient(create_app(settings)) as client:
        r = client.delete("/procedures/nope")
        assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
        for token in ("t-ops", "t-ci", "t-default"):
            r = client.delete("/procedures/nope", headers={"authorization": f"Bearer {token}"})
            assert r.status_code == 404, token  # past the token check
        r = client.delete("/procedures/nope", headers={"x-api-token": "t-wrong"})
        assert r.status_code == 401


def test_every_write_is_in_the_audit_trail_with_its_client_and_token(tmp_path, monkeypatch):
    monkeypatch.setenv("OPSYNTH_API_TOKENS", '{"ops": "t-ops", "ci": "t-ci"}')
    settings = Settings(data_dir=tmp_path, start_method="spawn")
    request = {"scenario": {"name": "mal03", "params": {"magnitude": 1.2}}}
    with TestClient(create_app(settings)) as client:
        client.app.state.dispatcher.stop()  # the job stays queued: only the trail is tested
        refused = client.post("/synthesize", json=request)
        accepted = client.post(
            "/synthesize", json=request, headers={"authorization": "Bearer t-ops"}
        )
        pid = accepted.json()["id"]
        client.delete(f"/procedures/{pid}", headers={"x-api-token": "t-ci"})
        client.get(f"/procedures/{pid}")  # a read is not a write
        trail = client.app.state.store.audit()
    assert refused.status_code == 401 and accepted.status_code == 202
    assert [(a.method, a.path, a.status, a.target, a.token) for a in trail] == [
        ("POST", "/synthesize", 401, None, None),
        ("POST", "/synthesize", 202, pid, "ops"),
        ("DELETE", f"/procedures/{pid}", 200, pid, "ci"),
    ]
    assert {a.client for a in trail} == {"testclient"}
    assert trail[1].request_id == accepted.headers["x-request-id"]
    assert trail[0].at <= trail[1].at <= trail[2].at
