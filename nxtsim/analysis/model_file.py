"""Reading a model file (``.npz``) safely, for :meth:`nxtsim.analysis.model.FrequentistModel.load`.

A model file is a zip archive of numpy arrays. It is opened through the project's safe reader
(:func:`nxtsim.files.open_regular_file`: a pipe, a device or a folder is refused before a byte is
read, so ``/dev/zero`` cannot fill the memory nor a FIFO hang), an empty file or one that is not a
zip archive is named as such, and the arrays' unpacked size is checked before any is unpacked.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np

from nxtsim.errors import ModelError
from nxtsim.files import open_regular_file, path_exists, short_path

__all__ = ["MODEL_FIELDS", "MAX_MODEL_BYTES", "MAX_UNPACKED_BYTES", "read_model_arrays"]

MODEL_FIELDS = ("format_version", "counts", "reward_sum", "reward_sq_sum", "provenance")
MAX_MODEL_BYTES = 256 * 1024**2  # a model of 1000 states x 20 actions is some 10 MB
MAX_UNPACKED_BYTES = 1024**3  # the arrays unpacked: a zip of zeros must not fill the memory
_NOT_A_MODEL = "not a model file (.npz written by nxtsim)"


def _check_archive(f, shown: str) -> None:
    """Refuse an archive whose members would unpack to more than MAX_UNPACKED_BYTES."""
    with zipfile.ZipFile(f) as archive:
        unpacked = sum(info.file_size for info in archive.infolist())
    if unpacked > MAX_UNPACKED_BYTES:
        raise ModelError(
            f"{shown}: {_NOT_A_MODEL}: its arrays unpack to {unpacked:,} bytes, more than the "
            f"{MAX_UNPACKED_BYTES:,} any model needs"
        )
    f.seek(0)


def read_model_arrays(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of the model file ``path`` (each of MODEL_FIELDS); a ModelError names the file
    and what is wrong with it."""
    path = Path(path)
    shown = short_path(path)
    if not path_exists(path, "model file", ModelError):
        raise ModelError(f"{shown}: no such model file (make one with nxtsim collect or model)")
    with open_regular_file(path, "model file", ModelError, MAX_MODEL_BYTES) as f:
        if os.fstat(f.fileno()).st_size == 0:
            raise ModelError(f"{shown}: {_NOT_A_MODEL}: the file is empty")
        try:
            _check_archive(f, shown)
            with np.load(f, allow_pickle=False) as data:
                missing = [k for k in MODEL_FIELDS if k not in data.files]
                if missing:
                    raise ModelError(
                        f"{shown}: not an nxtsim model, missing field(s) {', '.join(missing)}"
                    )
                return {k: data[k] for k in MODEL_FIELDS}
        except zipfile.BadZipFile:
            raise ModelError(f"{shown}: {_NOT_A_MODEL}: it is not a zip archive") from None
        except (OSError, ValueError, EOFError, zipfile.LargeZipFile) as exc:
            raise ModelError(f"{shown}: {_NOT_A_MODEL}: {exc}") from None
