"""``ppl-ige data fetch`` in Python: the authors' BToM release, downloaded, checked, converted.

The release (Baker, Jara-Ettinger, Saxe & Tenenbaum 2017; GitHub repository clbaker/BToM at
:data:`.release.RELEASE_COMMIT`) comes as GitHub's zip archive of that commit
(:data:`RELEASE_URL`), or from a local copy laid out as the repository (``source=``). Every
release file read is checked against :data:`.release.RELEASE_SHA256`, converted
(:func:`.release.convert_release`) and written, all or nothing, into the data directory
(default :func:`.data.files.user_data_dir`, where :func:`.data.files.find_data_dir` looks).

The download goes to a temporary directory that is removed afterwards, whatever happens; the
converted files go to a temporary directory beside the destination that is renamed into place
only when complete (:func:`.release.write_converted`). Every failure is a :class:`FetchError`
with a one-line message.
"""

from __future__ import annotations

import os
import tempfile
import urllib.error
import urllib.request
import zipfile
from pathlib import Path, PurePosixPath

from .release import (
    RELEASE_COMMIT,
    RELEASE_REPOSITORY,
    RELEASE_SHA256,
    check_release,
    convert_release,
    write_converted,
)

__all__ = ["RELEASE_URL", "FetchError", "fetch_release"]

RELEASE_URL = f"https://github.com/{RELEASE_REPOSITORY}/archive/{RELEASE_COMMIT}.zip"
"""GitHub's zip archive of the release at the pinned commit."""
CHUNK = 1 << 16


class FetchError(RuntimeError):
    """The release could not be fetched, checked or converted (a one-line reason)."""


def fetch_release(dest: str | os.PathLike | None = None, *, source: str | os.PathLike | None = None,
                  url: str = RELEASE_URL, progress: bool = True, timeout: float = 60.0) -> Path:
    """Download (or read) the release, check it, convert it and store it.

    :param dest: the data directory to create or replace (default :func:`.data.files.user_data_dir`).
    :param source: a local copy of the release (no network); None downloads ``url``.
    :param url: where the zip archive is (default GitHub's, :data:`RELEASE_URL`).
    :param progress: a tqdm progress bar for the download.
    :param timeout: seconds to wait for the server before giving up.
    :returns: ``dest``, now holding the files :mod:`~ppl_ige.models.btom.data` reads.
    :raises FetchError: no network, a partial download, a checksum mismatch, or a folder or
        archive that is not the release; nothing is left half-written.
    """
    from .files import user_data_dir

    dest = Path(dest).expanduser() if dest is not None else user_data_dir()
    if source is not None:
        source = Path(source).expanduser()
        if not source.is_dir():
            raise FetchError(f"--from {source}: no such directory")
        return _convert_into(source, dest)
    with tempfile.TemporaryDirectory(prefix="ppl_ige_fetch_") as work:
        archive = Path(work) / "release.zip"
        _download(url, archive, progress, timeout)
        root = _extract_release(archive, Path(work) / "release")
        return _convert_into(root, dest)


def _convert_into(root: Path, dest: Path) -> Path:
    try:
        objects = convert_release(check_release(root))
    except ValueError as e:
        raise FetchError(str(e)) from None
    try:
        return write_converted(objects, dest)
    except OSError as e:
        raise FetchError(f"cannot write {dest}: {e.strerror or e}") from None


def _download(url: str, path: Path, progress: bool, timeout: float) -> None:
    """Stream ``url`` into ``path``; a size short of the server's Content-Length is an error."""
    from tqdm import tqdm

    try:
        with urllib.request.urlopen(url, timeout=timeout) as response:
            length = response.headers.get("Content-Length")
            total = int(length) if length and length.isdigit() else None
            received = 0
            with open(path, "wb") as fh, tqdm(total=total, unit="B", unit_scale=True, unit_divisor=1024,
                                              desc="BToM release", disable=not progress, leave=False) as bar:
                for block in iter(lambda: response.read(CHUNK), b""):
                    fh.write(block)
                    received += len(block)
                    bar.update(len(block))
    except urllib.error.HTTPError as e:
        raise FetchError(f"cannot download {url}: HTTP {e.code} {e.reason}") from None
    except urllib.error.URLError as e:
        raise FetchError(f"cannot download {url}: {e.reason} (no network? use --from DIR with a local "
                         "copy of the release)") from None
    except (OSError, ValueError) as e:
        what = "the connection broke off" if not isinstance(e, ValueError) else str(e)
        raise FetchError(f"partial download of {url}: {what}; nothing was written") from None
    if total is not None and received < total:
        raise FetchError(f"partial download of {url}: {received} of {total} bytes; nothing was written")


def _extract_release(archive: Path, into: Path) -> Path:
    """The release files of :data:`.release.RELEASE_SHA256` from GitHub's archive (one top folder,
    ``BToM-<commit>/``), extracted under ``into``.

    :raises FetchError: an archive that is not a complete zip, or not the release.
    """
    try:
        with zipfile.ZipFile(archive) as z:
            names = [n for n in z.namelist() if not n.endswith("/")]
            tops = {PurePosixPath(n).parts[0] for n in names}
            if len(tops) != 1:
                raise FetchError(f"the archive is not the BToM release: {len(tops)} top-level folders, "
                                 "expected 1")
            top = tops.pop()
            have = set(names)
            missing = [n for n in RELEASE_SHA256 if f"{top}/{n}" not in have]
            if len(missing) == len(RELEASE_SHA256):
                raise FetchError(f"the archive is not the BToM release ({RELEASE_REPOSITORY} at "
                                 f"{RELEASE_COMMIT}): none of its data files, e.g. {missing[0]}, is in it")
            for name in RELEASE_SHA256:
                if name in missing:
                    continue
                target = into / name
                target.parent.mkdir(parents=True, exist_ok=True)
                with z.open(f"{top}/{name}") as src, open(target, "wb") as out:
                    for block in iter(lambda: src.read(CHUNK), b""):
                        out.write(block)
    except (zipfile.BadZipFile, EOFError) as e:
        raise FetchError(f"the download is not a complete zip archive ({e}); partial download? "
                         "nothing was written") from None
    return into
