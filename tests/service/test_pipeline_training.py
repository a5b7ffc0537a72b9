"""Candidate plans trained side by side and policy families stored and reused, through the
real app and pipeline (tiny PPO budgets)."""

import pytest


@pytest.fixture(scope="module")
def client(pipeline_client):
    return pipeline_client


def test_candidates_are_trained_and_the_best_kept(client, submit, finished):
    pid = submit(
        client,
        "mal03",
        {"magnitude": 1.2},
        timesteps=512,
        training={"timesteps": 512, "seed": 1, "candidates": 2},
    )
    body = finished(client, pid)
    assert body["status"] == "done", body["error"]
    cands = body["candidates"]
    assert [c["rank"] for c in cands] == [1, 2]
    assert cands[0]["elements"] == ["PC130.SV"] and cands[1]["elements"] != ["PC130.SV"]
    assert sum(c["chosen"] for c in cands) == 1
    chosen = next(c for c in cands if c["chosen"])
    assert chosen["kpis"]["reward"] == max(c["kpis"]["reward"] for c in cands)
    assert body["kpis"]["proposed"]["reward"] == chosen["kpis"]["reward"]
    e = client.get(f"/procedures/{pid}/explanation").json()
    assert len(e["candidates"]) == 2


def test_a_family_policy_is_stored_and_reused_inside_its_ranges(client, submit, finished):
    ranges = {"magnitude": [1.0, 1.2], "ramp_min": [0, 10]}
    first = submit(
        client,
        "mal03",
        {"magnitude": 1.1, "ramp_min": 5},
        training={"timesteps": 2048, "seed": 2, "ranges": ranges},
    )
    body = finished(client, first)
    assert body["status"] == "done", body["error"] and body["reused"] is None
    inside = submit(client, "mal03", {"magnitude": 1.15, "ramp_min": 2})
    again = finished(client, inside, comparisons=False)
    assert again["status"] == "done" and again["reused"]["trained_by"] == first
    assert again["reused"]["ranges"] == {"magnitude": [1.0, 1.2], "ramp_min": [0.0, 10.0]}
    assert again["procedure"]["steps"]
    # done with the stored policy's procedure first; the oracle follows as an update
    assert again["comparisons"] in ("pending", "done")
    stream = client.get(f"/procedures/{inside}/events", params={"poll_s": 0.05}).text
    kinds = [line.removeprefix("event: ") for line in stream.splitlines() if "event: " in line]
    assert kinds[-3:] == ["status", "comparisons", "end"], kinds
    assert '"status":"done"' in stream.replace(" ", "")
    later = client.get(f"/procedures/{inside}").json()
    assert later["comparisons"] == "done" and later["kpis"]["oracle"]["reward"] > 0
    assert later["procedure"]["steps"] == again["procedure"]["steps"]
    assert all(v["of_oracle"] is not None for v in later["procedure"]["variants"])
    # below the range (its oracle takes 2 s of CPU; at 0.95 it took 12 s)
    outside = submit(client, "mal03", {"magnitude": 0.98}, timesteps=256)
    assert finished(client, outside)["reused"] is None


def test_ranges_must_cover_the_request(client):
    r = client.post(
        "/synthesize",
        json={
            "scenario": {"name": "mal03", "params": {"magnitude": 0.95}},
            "training": {"ranges": {"magnitude": [1.0, 1.2]}},
        },
    )
    assert r.status_code == 422
    assert "lies outside the range 1..1.2" in r.json()["detail"][0]["msg"]
