"""Roles, tokens and the audit log through a real ``gcs serve`` (subprocess, real SQLite
file): the 401/403 matrix, tokens made and revoked by the CLI and by the API without a
restart, audit rows, the Host check, ``--token-file`` and the start-up warnings."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from gcs.commands.serve import warnings
from gcs.config import settings_from
from tests.gcs.api import hostile as h
from tests.gcs.api.serving import TOKEN, Serve

MISSION = {"scenario": h.scenario([h.square(0, 20, 25)])}


def gcs(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "gcs", *args], capture_output=True, text=True, timeout=60
    )


def ws_code(port: int, token: str | None) -> int | str:
    """The WebSocket's close code, or "hello" when it greets."""
    url = f"ws://127.0.0.1:{port}/api/ws" + (f"?token={token}" if token else "")
    with connect(url, open_timeout=20) as ws:
        try:
            return json.loads(ws.recv(timeout=20))["type"]
        except ConnectionClosed as exc:
            return exc.rcvd.code


def wait_for(probe, timeout=15.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if probe():
            return True
        time.sleep(0.2)
    return False


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    """A service whose reads need a token (``--read-auth``: what any non-loopback bind
    does), with a mission in it."""
    srv = Serve(tmp_path_factory.mktemp("sec") / "data", "--read-auth")
    with srv.client() as c:
        assert c.post("/api/missions", json=MISSION).status_code == 201
    yield srv
    srv.stop()


def make_token(srv, role: str) -> tuple[int, str]:
    with srv.client() as c:
        r = c.post("/api/tokens", json={"role": role, "name": f"{role} test"})
    assert r.status_code == 201, r.text
    return r.json()["id"], r.json()["token"]


def test_role_matrix(guarded):
    srv = guarded
    tokens = {"none": None, "wrong": "not-a-real-token-123"}
    for role in ("viewer", "operator", "admin"):
        tokens[role] = make_token(srv, role)[1]
    tokens["serve"] = TOKEN
    calls = [  # (method, path, body, least role)
        ("GET", "/api/missions", None, "viewer"),
        ("GET", "/api/missions/1", None, "viewer"),
        ("GET", "/api/events", None, "viewer"),
        ("GET", "/api/vehicles", None, "viewer"),
        ("POST", "/api/missions", MISSION, "operator"),
        ("POST", "/api/vehicles/1/commands", {"command": "rtl"}, "operator"),
        ("DELETE", "/api/missions/999", None, "operator"),
        ("GET", "/api/tokens", None, "admin"),
        ("GET", "/api/audit", None, "admin"),
        ("POST", "/api/tokens", {"role": "viewer"}, "admin"),
    ]
    rank = {"viewer": 0, "operator": 1, "admin": 2, "serve": 2}
    table = []
    for who, token in tokens.items():
        with srv.client(token) as c:
            for method, path, body, need in calls:
                r = c.request(method, path, json=body)
                if token is None:
                    want = {401}
                elif who == "wrong" or rank[who] < rank[need]:
                    want = {403}
                else:  # allowed: whatever the endpoint answers (404 no vehicle, 201...)
                    want = {200, 201, 204, 404}
                table.append(f"{who:8} {method:6} {path:28} {r.status_code}")
                assert r.status_code in want, (who, method, path, r.status_code, r.text)
                if r.status_code == 403 and who != "wrong":
                    assert f"needs the {need} role" in r.json()["detail"]
            assert c.get("/api/health").status_code == 200  # open to every caller
            me = c.get("/api/whoami").json()
            assert me["role"] == {"none": None, "wrong": None, "serve": "admin"}.get(who, who)
            assert me["reads_need_token"] is True
    print("\n".join(table))
    with srv.client(None) as c:  # a read may carry ?token= (an <img>); a POST may not
        assert c.get("/api/missions", params={"token": tokens["viewer"]}).status_code == 200
        assert c.get("/api/missions", params={"token": "not-a-real-token"}).status_code == 403
        r = c.post("/api/missions", json=MISSION, params={"token": tokens["operator"]})
        assert r.status_code == 401
    assert ws_code(srv.port, None) == 4401
    assert ws_code(srv.port, "not-a-real-token-123") == 4403
    assert ws_code(srv.port, tokens["viewer"]) == "hello"


def test_tokens_by_api_without_restart_and_the_audit_log(guarded):
    srv = guarded
    tid, viewer = make_token(srv, "viewer")
    with srv.client(viewer) as c:
        assert c.get("/api/missions").status_code == 200
    with srv.client() as c:
        listed = c.get("/api/tokens").json()
        assert any(t["id"] == tid and not t["revoked"] for t in listed)
        assert all("token" not in t and "token_hash" not in t for t in listed)
        assert c.delete(f"/api/tokens/{tid}").json()["revoked"] is True
        assert c.delete("/api/tokens/99999").status_code == 404
    with srv.client(viewer) as c:
        r = c.get("/api/missions")
        assert r.status_code == 403 and "revoked" in r.json()["detail"]
    op_id, operator = make_token(srv, "operator")
    with srv.client(operator) as c:
        assert c.post("/api/missions", json=MISSION).status_code == 201
    with srv.client(None) as c:
        assert c.post("/api/missions", json=MISSION).status_code == 401
    with srv.client() as c:
        rows = c.get("/api/audit", params={"limit": 5000}).json()
    assert rows and all(
        set(r) >= {"time", "token_id", "role", "method", "path", "status"} for r in rows
    )
    mine = [r for r in rows if r["token_id"] == op_id]
    assert [(r["method"], r["path"], r["status"], r["role"]) for r in mine] == [
        ("POST", "/api/missions", 201, "operator")
    ]
    assert any(r["status"] == 401 and r["role"] is None for r in rows)
    assert any(r["method"] == "DELETE" and r["path"] == f"/api/tokens/{tid}" for r in rows)
    assert all(r["method"] != "GET" for r in rows)  # reads are not audited


def test_tokens_by_cli_on_the_running_service(guarded, tmp_path):
    srv = guarded  # the module's service: the CLI writes to the store it reads
    data = srv.data_dir
    made = gcs("token", "create", "--role", "viewer", "--name", "cli", "--data-dir", str(data))
    assert made.returncode == 0, made.stderr
    token = made.stdout.strip()
    assert len(token) >= 43 and "\n" not in token and "created" in made.stderr
    with srv.client(token) as c:  # no restart: the service sees it within seconds
        assert wait_for(lambda: c.get("/api/missions").status_code == 200)
        assert c.post("/api/missions", json=MISSION).status_code == 403  # a viewer
    listed = gcs("token", "list", "--data-dir", str(data))
    assert listed.returncode == 0 and listed.stdout.startswith("id\trole\tstate\t")
    assert token not in listed.stdout
    (row,) = [x.split("\t") for x in listed.stdout.splitlines()[1:] if x.endswith("\tcli")]
    assert row[1:3] == ["viewer", "active"]  # other tests of the module made tokens too
    tid = row[0]
    revoked = gcs("token", "revoke", tid, "--data-dir", str(data))
    assert revoked.returncode == 0 and "revoked" in revoked.stdout
    with srv.client(token) as c:
        assert wait_for(lambda: c.get("/api/missions").status_code == 403)
    bad = gcs("token", "revoke", "999", "--data-dir", str(data))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "no token 999" in bad.stderr
    bad = gcs("token", "create", "--role", "root", "--data-dir", str(data))
    assert bad.returncode == 2
    bad = gcs("token", "list", "--data-dir", str(tmp_path / "nowhere"))
    assert bad.returncode == 2 and "no gcs.sqlite" in bad.stderr
    assert oct((data / "gcs.sqlite").stat().st_mode & 0o777) == "0o600"


def test_reads_open_on_loopback_by_default_and_the_host_check(tmp_path):
    srv = Serve(tmp_path / "data", "--allowed-host", "gcs.example.org")
    try:
        with srv.client(None) as c:
            assert c.get("/api/missions").status_code == 200  # loopback: reads open
            assert c.post("/api/missions", json=MISSION).status_code == 401
            assert c.get("/api/whoami").json()["reads_need_token"] is False
            for host, code in (
                ("evil.example", 400),
                ("127.0.0.1:8000", 200),
                ("localhost", 200),
                ("[::1]:8000", 200),
                ("gcs.example.org", 200),
                ("app.localhost:1", 200),
            ):
                r = c.get("/api/health", headers={"Host": host})
                assert r.status_code == code, (host, r.text)
            r = c.get("/api/missions", headers={"Host": "rebind.attacker.test"})
            assert r.status_code == 400 and "GCS_ALLOWED_HOSTS" in r.json()["detail"]
        with pytest.raises((InvalidStatus, ConnectionClosed, OSError)):
            url = f"ws://127.0.0.1:{srv.port}/api/ws?token={TOKEN}"
            with connect(url, open_timeout=10, additional_headers={"Host": "evil.example"}) as ws:
                ws.recv(timeout=10)
    finally:
        srv.stop()


def test_token_file_and_warnings(tmp_path):
    path = tmp_path / "token"
    path.write_text("file-token-0123456789\n")
    srv = Serve(tmp_path / "data", "--token-file", str(path), token=None)
    try:
        assert srv.url.endswith("token=file-token-0123456789")
        # loopback, no --token: quiet (the data dir's path holds this test's name, "warnings")
        assert not [x for x in srv.err if "warning:" in x]
        with srv.client("file-token-0123456789") as c:
            assert c.get("/api/whoami").json()["role"] == "admin"
    finally:
        srv.stop()
    srv = Serve(tmp_path / "data2", "--token", "cli-token-0123456789", token=None)
    try:
        assert any("visible" in x and "GCS_TOKEN" in x and "--token-file" in x for x in srv.err)
    finally:
        srv.stop()
    wide = settings_from({"host": "0.0.0.0", "token": TOKEN})
    assert wide.reads_need_token and not wide.loopback
    lines = warnings(wide, token_on_command_line=False)
    assert len(lines) == 1 and "every network interface" in lines[0] and "plain HTTP" in lines[0]
    for host in ("127.0.0.1", "::1", "localhost", "127.0.0.5"):
        s = settings_from({"host": host})
        assert s.loopback and not s.reads_need_token and warnings(s, False) == []
    assert settings_from({"host": "127.0.0.1", "read_auth": True}).reads_need_token
    bad = gcs("serve", "--token-file", str(tmp_path / "missing"), "--port", "1")
    assert bad.returncode == 2 and "token-file" in bad.stderr
    bad = gcs("serve", "--tls-cert", str(path), "--port", "1")
    assert bad.returncode == 2 and "tls_key" in bad.stderr
