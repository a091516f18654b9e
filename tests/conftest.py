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
"""

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import torch

torch.set_num_threads(1)

_SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _default(variable: str, folder: Path) -> None:
    if not os.environ.get(variable) and folder.is_dir():
        os.environ[variable] = str(folder)


def _converted_release() -> Path:
    from ppl_ige.models.btom.fetch import fetch_release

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
