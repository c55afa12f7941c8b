"""Where a sweep's units run: in this process, a process pool, or a Dask cluster.

``map_units(fn, units, executor, workers)`` yields ``(unit, fn(unit))`` as they finish; the
results do not depend on the executor (each unit is a plain JSON-able dict computed on its own):

* ``"serial"`` (or None): in this process, in order;
* ``"process"``: a process pool of ``workers`` (default all cores);
* ``"dask://HOST:PORT"`` or a ``dask.distributed.Client``: a Dask cluster.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from nxtsim.errors import RunError

__all__ = ["map_units"]


def map_units(
    fn: Callable[[dict], dict],
    units: Sequence[dict],
    executor: Any = "serial",
    workers: int | None = None,
) -> Iterator[tuple[dict, dict]]:
    """Yield ``(unit, fn(unit))`` as they finish, on the chosen executor (module docstring)."""
    if not units:
        return
    if executor in (None, "serial"):
        for u in units:
            yield u, fn(u)
        return
    if executor == "process":
        from concurrent.futures import ProcessPoolExecutor, as_completed

        n = workers or os.cpu_count() or 1
        with ProcessPoolExecutor(max_workers=min(n, len(units))) as pool:
            futures = {pool.submit(fn, u): u for u in units}
            try:
                for f in as_completed(futures):
                    yield futures[f], f.result()
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
        return
    client, own = _dask_client(executor)
    try:
        from distributed import as_completed as dask_completed

        futures = client.map(fn, list(units), pure=False)
        index = {f.key: u for f, u in zip(futures, units, strict=True)}
        for f in dask_completed(futures):
            yield index[f.key], f.result()
    finally:
        if own:
            client.close()


def _dask_address(executor: str) -> str:
    """``HOST:PORT`` of ``dask://HOST:PORT``, or a RunError saying what is missing."""
    host, _, port = executor[len("dask://") :].rpartition(":")
    if not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise RunError(
            f"--executor {executor!r}: give the Dask scheduler as dask://HOST:PORT, "
            "for example dask://localhost:8786"
        )
    return f"{host}:{port}"


def _dask_client(executor):
    if isinstance(executor, str):
        if not executor.startswith("dask://"):
            raise RunError(f"--executor {executor!r}: use serial, process, or dask://HOST:PORT")
        try:
            from distributed import Client
        except ImportError:
            raise RunError(
                "--executor dask:// needs dask.distributed: pip install 'nxtsim[dask]'"
            ) from None
        address = "tcp://" + _dask_address(executor)
        try:
            return Client(address, timeout=10), True
        except OSError as exc:
            raise RunError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    return executor, False  # a dask.distributed.Client
