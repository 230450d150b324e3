"""Field jobs through the supervisor's API, on a served simulated robot (real processes, loopback):
a bad value is a 422 naming its key and nothing starts; saved fields; a start from a saved
field; a wrong row count answered from the alert; a field stopped and resumed at the next row,
both runs linked and covering the field together; the progress in the state and run.json."""

from __future__ import annotations

import json

import pytest

from harness.serve import Server, wait_for


@pytest.fixture()
def srv(tmp_path):
    s = Server(tmp_path / "runs", field="tiny", token="t")
    yield s
    s.close()


def _runs(srv) -> list[dict]:
    return srv.client.get("/api/recordings").json()


def test_a_bad_value_names_its_key_and_nothing_starts(srv):
    wait_for(lambda: srv.client.get("/api/config").json()["job"]["max_speed"], timeout=30)
    for body, key in [({"speed": 5}, "speed"), ({"rows": 0}, "rows"), ({"start_row": 3}, "start_row"),
                      ({"first_turn": "up"}, "first_turn"), ({"rows": "many"}, "rows"), ({"bogus": 1}, "bogus"),
                      ({"rows": True}, "rows"), ({"resumes": "../x"}, "resumes"), ({"resumes": "20990101-000000"}, "resumes")]:  # fmt: skip
        r = srv.post("/api/start", json=body)
        assert r.status_code == (404 if body.get("resumes") == "20990101-000000" else 422), (body, r.text)
        assert r.json()["detail"][0]["loc"] == ["body", key], r.json()
    assert srv.state()["mode"] == "idle" and _runs(srv) == []  # nothing started, no run left behind
    assert srv.post("/api/start", json={"rows": 4}, headers={}).status_code == 401


def test_saved_fields_and_a_start_from_one(srv):
    assert srv.client.get("/api/fields").json() == []
    assert srv.client.put("/api/fields/north", json={"rows": 4}).status_code == 401  # changes need the token
    r = srv.client.put("/api/fields/north", json={"rows": 4, "first_turn": "left", "speed": 0.35}, headers=srv.auth())
    assert r.status_code == 200 and r.json()["rows"] == 4
    assert srv.client.put("/api/fields/..", json={}, headers=srv.auth()).status_code in (404, 422)
    assert srv.client.put("/api/fields/north", json={"rows": -1}, headers=srv.auth()).status_code == 422
    assert srv.client.get("/api/fields/north").json()["first_turn"] == "left"
    r = srv.post("/api/start", json={"field": "north"})
    assert r.status_code == 200, r.text
    assert r.json()["job"] == {"field": "north", "rows": 4, "first_turn": "left", "speed": 0.35}  # the saved job filled in
    p = wait_for(lambda: srv.state()["progress"], timeout=10)
    assert p["rows_total"] == 4 and p["start_row"] == 1 and p["first_turn_by"] == "job"
    wait_for(lambda: srv.state()["rows_done"] >= 1, timeout=90, interval=0.5)
    p = srv.state()["progress"]
    assert p["rows_done"] == 1 and p["time_left_s"] > 0 and p["area_ha"] > 0 and p["speed_mps"] > 0
    srv.post("/api/stop")
    wait_for(lambda: _runs(srv) and _runs(srv)[0]["outcome"] == "stopped", timeout=15)
    saved = wait_for(lambda: srv.client.get("/api/fields/north").json().get("learned"), timeout=15)
    assert 2.5 < saved["row_length"] < 4.0 and 0.5 < saved["row_spacing"] < 0.7  # tiny: 3 m rows, 0.6 m apart
    assert srv.client.delete("/api/fields/north", headers=srv.auth()).status_code == 200
    assert srv.client.get("/api/fields/north").status_code == 404


def test_a_wrong_row_count_is_answered_from_the_alert(srv):
    assert srv.post("/api/start", json={"rows": 3}).status_code == 200  # tiny has 4 rows
    alert = wait_for(lambda: next((a for a in srv.state()["alerts"] if a["kind"] == "field_end"), None), timeout=150, interval=0.3)
    assert alert["severity"] == "takeover_request" and alert["cause"] == "O_F sees no field edge after 3 of 3 rows"
    assert alert["choices"] == ["continue", "end"] and alert["row"] == 3
    wait_for(lambda: srv.state()["mode"] == "paused", timeout=5)
    assert srv.post(f"/api/alerts/{alert['id']}/choose", json={"choice": "maybe"}).status_code == 422
    assert srv.post(f"/api/alerts/{alert['id'] + 99}/choose", json={"choice": "continue"}).status_code == 409
    assert srv.post(f"/api/alerts/{alert['id']}/choose", json={"choice": "continue"}).status_code == 200
    wait_for(lambda: srv.state()["mode"] == "done", timeout=120, interval=0.5)
    run = wait_for(lambda: _runs(srv) and _runs(srv)[0].get("coverage_pct") is not None and _runs(srv)[0], timeout=30)
    assert run["coverage_pct"] == 100.0 and run["progress"]["rows_done"] == 4
    full = srv.client.get(f"/api/runs/{run['id']}").json()
    assert [a["resolution"] for a in full["alerts"] if a["kind"] == "field_end"] == ["chose_continue"]


def test_a_stopped_field_resumed_at_the_next_row_covers_it(srv, tmp_path):
    assert srv.post("/api/start", json={"field": "south", "rows": 4}).status_code == 200
    wait_for(lambda: srv.state()["rows_done"] >= 2, timeout=150, interval=0.5)
    srv.post("/api/stop")
    first = wait_for(lambda: _runs(srv) and _runs(srv)[0].get("coverage_pct") is not None and _runs(srv)[0], timeout=30)
    assert first["outcome"] == "stopped" and first["resume_at"] == 3 and first["coverage_pct"] < 100
    # the operator puts the robot at the start of row 3 (the simulator's hand), then starts there
    assert srv.post("/api/robot/place", json={"row": 3}).status_code == 200
    body = {"field": "south", "start_row": 3, "first_turn": first["first_turn"], "resumes": first["id"]}
    assert srv.post("/api/start", json=body).status_code == 200
    wait_for(lambda: srv.state()["mode"] == "done", timeout=150, interval=0.5)
    second = wait_for(lambda: _runs(srv)[0].get("combined") and _runs(srv)[0], timeout=30)
    assert second["resumes"] == first["id"] and second["progress"]["rows_done"] == 4 and second["progress"]["start_row"] == 3
    assert second["combined"]["coverage_pct"] == 100.0 and second["combined"]["runs"] == [first["id"], second["id"]]
    assert second["coverage_pct"] < 100  # alone it covered rows 3 and 4 only
    again = srv.client.get(f"/api/runs/{first['id']}").json()
    assert again["resumed_by"] == second["id"]
    on_disk = json.loads((tmp_path / "runs" / second["id"] / "run.json").read_text())
    assert on_disk["job"]["start_row"] == 3 and on_disk["progress"]["last_row_by"] == "count"
