"""Looking back at a run (issue 21): its summary keeps the events and the operators'
interventions, /api/runs/{id} gives the review page its track, errors and field, and an
operator with the token deletes a finished run (never the one under way). In Chromium: the
review page shows the figures and the trajectory, its rerun link opens the viewer on the
recording's URL, and deleting asks, works with the token and is refused without it."""

from __future__ import annotations

import os
import shutil
import urllib.parse

import httpx
import pytest

from harness.serve import Server, wait_for


@pytest.fixture(scope="module")
def srv(tmp_path_factory):
    s = Server(tmp_path_factory.mktemp("review") / "runs", token="review-token", rerun=True)
    yield s
    s.close()


def mode(srv) -> str:
    return srv.state()["mode"]


@pytest.fixture(scope="module")
def finished(srv) -> dict:
    """A run with a takeover, a release and an e-stop, ended by the e-stop."""
    assert srv.post("/api/start", operator="ann").status_code == 200
    wait_for(lambda: mode(srv) == "auto" and srv.state()["t"] > 2.0, timeout=30)
    running = srv.state()["recording"]
    assert srv.client.delete(f"/api/runs/{running}", headers=srv.auth()).status_code == 409  # the run under way stays
    r = srv.post("/api/takeover", operator="ann")
    lease = r.json()["lease"]
    wait_for(lambda: mode(srv) == "manual", timeout=5)
    assert srv.post("/api/release", headers={**srv.auth("ann"), "X-Lease": lease}).status_code == 200
    wait_for(lambda: mode(srv) == "auto" and srv.state()["t"] > 4.0, timeout=30)
    assert srv.post("/api/estop", operator="bo").status_code == 200
    wait_for(
        lambda: srv.state()["last_run"] and srv.state()["last_run"]["id"] == running and "coverage_pct" in srv.state()["last_run"],
        timeout=30,
    )
    assert srv.post("/api/estop/reset").status_code == 200
    return srv.client.get(f"/api/runs/{running}").json()


def test_a_runs_summary_keeps_its_interventions_and_events(srv, finished):
    kinds = [(i["kind"], i["by"]) for i in finished["interventions"]]
    assert kinds == [("takeover", "ann"), ("release", "ann"), ("estop", "bo")], kinds
    ts = [i["t"] for i in finished["interventions"]]
    assert ts == sorted(ts) and all(t > 0 for t in ts)
    assert finished["outcome"] == "estop"
    events = finished["events"]
    assert events and all({"t", "event", "mode"} <= set(e) for e in events)
    assert any("emergency" in e["event"].lower() or e["mode"] == "estop" for e in events)
    listed = {r["id"]: r for r in srv.client.get("/api/recordings").json()}[finished["id"]]
    assert listed["interventions_n"] == 3 and "events" not in listed  # the list stays light


def test_the_review_data_has_the_track_the_errors_and_the_field(finished):
    rv = finished["review"]
    assert len(rv["track"]) == len(rv["track_t"]) > 10
    assert set(rv["series"]) == {"t", "dtheta_deg", "dl_px", "w"} and len(rv["series"]["t"]) > 10
    assert rv["field"]["name"] == "tiny" and len(rv["rows_done"]) == len(rv["field"]["rows"])
    assert "crop_damage" in finished and finished["crop_damage"] >= 0
    assert finished["recording_final"] is True


def test_an_old_run_without_events_still_opens(srv):
    folder = srv.data / "20200101-000000"
    folder.mkdir(parents=True)
    (folder / "run.json").write_text('{"id": "20200101-000000", "outcome": "done", "field": "tiny"}')
    r = srv.client.get("/api/runs/20200101-000000").json()
    assert r["events"] == [] and r["interventions"] == [] and r["review"] is None
    assert srv.client.get("/runs/20200101-000000").status_code == 200
    assert srv.client.get("/api/runs/no-such-run").status_code == 404
    assert srv.client.get("/api/runs/..%2Fetc").status_code == 404


def test_deleting_a_run_needs_the_token(srv):
    folder = srv.data / "20200102-000000"
    folder.mkdir(parents=True)
    (folder / "run.json").write_text('{"id": "20200102-000000", "outcome": "stopped"}')
    (folder / "run.rrd").write_bytes(b"x")
    assert srv.client.delete("/api/runs/20200102-000000").status_code == 401
    assert srv.client.delete("/api/runs/20200102-000000", headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert folder.is_dir()
    r = srv.client.delete("/api/runs/20200102-000000", headers=srv.auth())
    assert r.status_code == 200 and r.json() == {"deleted": "20200102-000000"}
    assert not folder.exists() and srv.client.get("/api/runs/20200102-000000").status_code == 404
    assert srv.client.delete("/api/runs/20200102-000000", headers=srv.auth()).status_code == 404


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        if os.environ.get("CI"):
            raise RuntimeError("CI needs Debian's chromium for the browser tests (.ci/run installs it)")
        pytest.skip("needs Debian's chromium (apt-get install chromium) for the browser tests")
    api = pytest.importorskip("playwright.sync_api")
    with api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
        yield b
        b.close()


def open_review(browser, srv, run_id: str, token: str | None = None, width: int = 1300):
    ctx = browser.new_context(viewport={"width": width, "height": 1000}, bypass_csp=True)  # wait_for_function needs eval
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    if token:
        pg.goto(srv.url + "/")
        pg.evaluate(f"sessionStorage.setItem('rownav-token', {token!r})")
    pg.goto(f"{srv.url}/runs/{run_id}")
    pg.wait_for_function("document.body.dataset.ready === '1'", timeout=15000)
    return pg, errors


def test_the_review_page_shows_the_figures_trajectory_and_timeline(browser, srv, finished):
    pg, errors = open_review(browser, srv, finished["id"])
    figures = pg.locator("#figures").inner_text()
    assert "coverage" in figures and f"{finished['coverage_pct']:.1f} %" in figures and "interventions\t3" in figures
    assert pg.locator("#outcome").inner_text().lower() == "estop"
    rows = pg.locator("#interventions tbody tr").all_inner_texts()
    assert len(rows) == 3 and "takeover" in rows[0] and "ann" in rows[0] and "bo" in rows[2]
    # the trajectory is drawn in the track's red over the field
    red = "(() => { const d = document.getElementById('map').getContext('2d').getImageData(0,0,640,360).data;"
    red += " let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i] > 200 && d[i+1] < 70 && d[i+2] < 70) n++; return n; })()"
    assert pg.evaluate(red) > 50
    n_events = pg.locator("#events li").count()
    assert n_events == len(finished["events"]) > 0
    pg.locator("#events li").first.click()  # seeking: the cursor says when and where
    assert pg.locator("#cursor-info").inner_text().startswith("t = ")
    assert not errors, errors
    pg.screenshot(path=str(srv.data.parent / "review.png"))
    pg.context.close()


def test_the_rerun_link_opens_the_viewer_on_the_recording(browser, srv, finished):
    pg, _ = open_review(browser, srv, finished["id"])
    href = pg.locator("#rerun-open").get_attribute("href")
    assert pg.locator("#rerun-open").is_visible() and href
    url = urllib.parse.urlparse(href)
    assert urllib.parse.parse_qs(url.query)["url"] == [f"{srv.url}/api/recordings/{finished['id']}"]
    viewer = httpx.get(href, timeout=10)
    assert viewer.status_code == 200 and "rerun" in viewer.text.lower()
    assert httpx.get(f"{srv.url}/api/recordings/{finished['id']}", timeout=10).content[:4] == b"RRF2"
    pg.context.close()


def test_deleting_from_the_page_asks_and_needs_the_token(browser, srv):
    for rid in ("20200103-000000", "20200104-000000"):
        (srv.data / rid).mkdir(parents=True)
        (srv.data / rid / "run.json").write_text(f'{{"id": "{rid}", "outcome": "stopped"}}')
    pg, _ = open_review(browser, srv, "20200103-000000")  # no token
    pg.locator("#delete-run").click()
    assert "token" in pg.locator("#message").inner_text() and (srv.data / "20200103-000000").is_dir()
    pg.context.close()
    pg, _ = open_review(browser, srv, "20200104-000000", token=srv.token)
    pg.once("dialog", lambda d: d.dismiss())  # asked, and declined: kept
    pg.locator("#delete-run").click()
    assert (srv.data / "20200104-000000").is_dir()
    pg.once("dialog", lambda d: d.accept())
    pg.locator("#delete-run").click()
    pg.wait_for_url(srv.url + "/", timeout=10000)
    assert not (srv.data / "20200104-000000").exists()
    pg.context.close()
