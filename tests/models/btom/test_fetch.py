"""``ppl-ige data fetch``: the authors' release converted from a local copy (``--from``) and
downloaded from a server on 127.0.0.1 serving GitHub's archive layout, checked against the
project's JSON; no network, partial downloads, tampered files and folders that are not the
release fail with one line and leave nothing half-written."""

from __future__ import annotations

import http.server
import io
import json
import os
import threading
import zipfile
from pathlib import Path

import pytest

from ppl_ige.models.btom.data import EXP1_FILES, EXP2_FILES, load_exp1, load_exp2
from ppl_ige.models.btom.data.judgments import load_exp1_people, load_exp2_people, read_people_csv
from ppl_ige.models.btom.data.release import RELEASE_COMMIT, RELEASE_SHA256, STIMULI_MAT
from ppl_ige.models.cli import main

from .test_carts_stimuli import _differences
from .test_release import _assert_same

RELEASE_DIR = Path(os.environ.get("PPL_IGE_BTOM_RELEASE", "/nonexistent"))
REFERENCE_DIR = Path(os.environ.get("PPL_IGE_BTOM_REFERENCE", "/nonexistent"))
pytestmark = pytest.mark.skipif(not (RELEASE_DIR / STIMULI_MAT).is_file(),
                                reason="no BToM release at $PPL_IGE_BTOM_RELEASE")
TOP = f"BToM-{RELEASE_COMMIT}"


def _zip(files: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
    return buffer.getvalue()


@pytest.fixture(scope="module")
def archives() -> dict[str, bytes]:
    """What the server serves: GitHub's archive of the release (one top folder), a copy with one
    byte of one file changed, and an archive of something else."""
    files = {f"{TOP}/{name}": (RELEASE_DIR / name).read_bytes() for name in RELEASE_SHA256}
    files[f"{TOP}/README.md"] = b"BToM\n"
    tampered = dict(files)
    data = bytearray(tampered[f"{TOP}/{STIMULI_MAT}"])
    data[len(data) // 2] ^= 0xFF
    tampered[f"{TOP}/{STIMULI_MAT}"] = bytes(data)
    return {"release": _zip(files), "tampered": _zip(tampered),
            "other": _zip({"project-main/README.md": b"not it\n", "project-main/a.csv": b"1,2\n"})}


@pytest.fixture(scope="module")
def server(archives):
    """``http://127.0.0.1:PORT``: /release.zip, /tampered.zip, /other.zip; /partial.zip sends half
    the archive under the whole one's Content-Length; /cut.zip sends half with no length."""

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            name = self.path.strip("/").removesuffix(".zip")
            if name in archives:
                self._send(archives[name], len(archives[name]))
            elif name in ("partial", "cut"):
                body = archives["release"]
                self._send(body[: len(body) // 2], len(body) if name == "partial" else None)
            else:
                self.send_error(404)

        def _send(self, body: bytes, length: int | None):
            self.send_response(200)
            self.send_header("Content-Type", "application/zip")
            if length is not None:
                self.send_header("Content-Length", str(length))
            self.end_headers()
            self.wfile.write(body)
            self.close_connection = True

        def log_message(self, *args):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


def _fetch(capsys, *args) -> tuple[int, str, str]:
    status = main(["data", "fetch", *args])
    out, err = capsys.readouterr()
    return status, out, err


def _one_line_error(status: int, err: str, *phrases: str) -> None:
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for phrase in phrases:
        assert phrase in lines[0], lines[0]


def _check_against_reference(dest: Path) -> None:
    """Every converted file equals the project's JSON (Experiment 2's stimuli on every data
    field); people's judgments read back as the release's loaders give them."""
    for name in EXP1_FILES + EXP2_FILES[1:]:
        reference = json.loads((REFERENCE_DIR / name).read_text())
        _assert_same(json.loads((dest / name).read_text()), reference, name)
    reference = json.loads((REFERENCE_DIR / EXP2_FILES[0]).read_text())
    reference.pop("checks")
    assert _differences(json.loads((dest / EXP2_FILES[0]).read_text()), reference) == []
    for csv_name, loader in (("exp1_people.csv", load_exp1_people), ("exp2_people.csv", load_exp2_people)):
        ours, theirs = read_people_csv(dest / csv_name), loader(RELEASE_DIR)
        assert ours.scenarios == theirs.scenarios and ours.subjects == theirs.subjects
        for q in theirs.ratings:
            assert ((ours.ratings[q] == theirs.ratings[q]) | (ours.ratings[q] != ours.ratings[q])).all()
    manifest = json.loads((dest / "RELEASE.json").read_text())
    assert manifest["commit"] == RELEASE_COMMIT and manifest["files"] == RELEASE_SHA256


@pytest.mark.skipif(not (REFERENCE_DIR / EXP1_FILES[0]).is_file(),
                    reason="no project JSON at $PPL_IGE_BTOM_REFERENCE")
def test_from_a_local_copy_equals_the_projects_json(tmp_path, capsys):
    status, out, err = _fetch(capsys, "--from", str(RELEASE_DIR), "--dest", str(tmp_path / "btom"), "--json")
    assert status == 0, err
    report = json.loads(out)
    assert report["dest"] == str(tmp_path / "btom") and report["commit"] == RELEASE_COMMIT
    _check_against_reference(tmp_path / "btom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["btom"]


def test_a_download_gives_the_same_files_and_is_found_with_no_flags(tmp_path, capsys, monkeypatch, server):
    local = tmp_path / "local"
    assert _fetch(capsys, "--from", str(RELEASE_DIR), "--dest", str(local))[0] == 0
    monkeypatch.delenv("PPL_IGE_DATA", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "home"))
    status, out, err = _fetch(capsys, "--url", f"{server}/release.zip")
    assert status == 0, err
    dest = tmp_path / "home" / "ppl_ige" / "btom"
    assert str(dest) in out
    assert sorted(p.name for p in dest.iterdir()) == sorted(p.name for p in local.iterdir())
    for path in local.iterdir():
        assert (dest / path.name).read_bytes() == path.read_bytes(), path.name
    assert load_exp1().directory == dest.resolve() and load_exp2().directory == dest.resolve()
    assert main(["food-trucks", "--scenario", "1", "--json"]) == 0
    scenario = json.loads(capsys.readouterr().out)["scenarios"][0]
    assert scenario["id"] == 1 and abs(sum(scenario["belief"]) - 1) < 1e-9


@pytest.mark.parametrize("path,phrases", [
    ("partial.zip", ("partial download",)),
    ("cut.zip", ("not a complete zip archive",)),
    ("tampered.zip", (STIMULI_MAT, "does not match its SHA-256")),
    ("other.zip", ("not the BToM release",)),
    ("missing.zip", ("HTTP 404",)),
])
def test_a_bad_download_fails_in_one_line_and_keeps_the_old_data(tmp_path, capsys, server, path, phrases):
    dest = tmp_path / "btom"
    dest.mkdir()
    (dest / "exp1_stimuli.json").write_text("{}")
    status, _, err = _fetch(capsys, "--url", f"{server}/{path}", "--dest", str(dest))
    _one_line_error(status, err, *phrases)
    assert [p.name for p in dest.iterdir()] == ["exp1_stimuli.json"]
    assert (dest / "exp1_stimuli.json").read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["btom"]


def test_no_network_fails_in_one_line(tmp_path, capsys):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    url = f"http://127.0.0.1:{port}/x.zip"
    status, _, err = _fetch(capsys, "--url", url, "--dest", str(tmp_path / "btom"))
    _one_line_error(status, err, "cannot download", "--from")
    assert not (tmp_path / "btom").exists()


def test_a_folder_that_is_not_the_release_fails(tmp_path, capsys):
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "README.md").write_text("hello")
    status, _, err = _fetch(capsys, "--from", str(tmp_path / "src"), "--dest", str(tmp_path / "btom"))
    _one_line_error(status, err, "is not the BToM release")
    status, _, err = _fetch(capsys, "--from", str(tmp_path / "nowhere"), "--dest", str(tmp_path / "btom"))
    _one_line_error(status, err, "no such directory")
    status, _, err = _fetch(capsys, "--from", str(RELEASE_DIR), "--url", "http://127.0.0.1:1/x.zip")
    _one_line_error(status, err, "not both")
    assert not (tmp_path / "btom").exists()
