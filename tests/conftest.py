"""Test-session settings.

The models' tensors are small (16 goals, 343 desires): torch's intra-op threads only add
overhead there, and on a busy 2-core machine they made some tests several times slower.

The BToM data live outside the repository and the library never guesses where; the tests name
them through three variables (CI sets them; where one is unset, the session points it at the
folder beside the repository, ``shared/data/...``, if there):

- ``PPL_IGE_BTOM_RELEASE``: the authors' release (clbaker/BToM data files);
- ``PPL_IGE_BTOM_REFERENCE``: the project's JSON converted earlier, independently of this code,
  which the conversion tests compare against;
- ``PPL_IGE_DATA``: what the models read. Unset, the session converts the release into a
  temporary folder as ``ppl-ige data fetch --from`` does (a user's data after a fetch), or
  failing a release, uses the reference folder.

On a clone with none of them (no release, no reference, no ``PPL_IGE_DATA``, nothing fetched),
a test whose setup or body raises the loaders' ``DataNotFound`` is skipped with the loader's
message as the reason (:func:`pytest_runtest_setup`, :func:`pytest_runtest_call`), in this one
place rather than per test. Where the data are found, ``DataNotFound`` stays an error.
"""

import atexit
import functools
import os
import shutil
import tempfile
from pathlib import Path

import pytest
import torch

torch.set_num_threads(1)

_SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _default(variable: str, folder: Path) -> None:
    if not os.environ.get(variable) and folder.is_dir():
        os.environ[variable] = str(folder)


def _converted_release() -> Path:
    from ppl_ige.models.btom.data.fetch import fetch_release

    work = Path(tempfile.mkdtemp(prefix="ppl_ige_test_data_"))
    atexit.register(shutil.rmtree, work, ignore_errors=True)
    return fetch_release(work / "btom", source=os.environ["PPL_IGE_BTOM_RELEASE"], progress=False)


_default("PPL_IGE_BTOM_RELEASE", _SHARED_DATA / "btom-release")
_default("PPL_IGE_BTOM_REFERENCE", _SHARED_DATA / "btom")
if not os.environ.get("PPL_IGE_DATA"):
    if os.environ.get("PPL_IGE_BTOM_RELEASE"):
        os.environ["PPL_IGE_DATA"] = str(_converted_release())
    else:
        _default("PPL_IGE_DATA", Path(os.environ.get("PPL_IGE_BTOM_REFERENCE", "/nonexistent")))


@functools.cache
def btom_data_found() -> bool:
    """Whether the BToM data are where the loaders look (``PPL_IGE_DATA`` or the user's folder)."""
    from ppl_ige.models.btom.data import DataNotFound, find_data_dir

    try:
        find_data_dir()
    except DataNotFound:
        return False
    return True


def _is_data_not_found(error: BaseException) -> bool:
    """The loaders' ``DataNotFound``, raised here or in a notebook's kernel (nbclient's
    ``CellExecutionError`` names the kernel's exception in ``ename``)."""
    from ppl_ige.models.btom.data import DataNotFound

    return isinstance(error, DataNotFound) or getattr(error, "ename", None) == "DataNotFound"


def _skip_without_data():
    """Turn the loaders' ``DataNotFound`` into a skip with its message, where no data exist."""
    try:
        return (yield)
    except Exception as e:
        if not _is_data_not_found(e) or btom_data_found():
            raise
        reason = str(getattr(e, "evalue", e))
        pytest.skip(f"no BToM data ({reason}); set PPL_IGE_DATA or run `ppl-ige data fetch`")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item):
    """Fixtures that load the BToM data: skip without them (module docstring)."""
    return (yield from _skip_without_data())


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    """Test bodies that load the BToM data: skip without them (module docstring)."""
    return (yield from _skip_without_data())
