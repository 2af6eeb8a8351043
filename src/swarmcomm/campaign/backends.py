"""Where batches run: in the driver's process, on a local process pool, or on a Dask cluster.

Every backend offers ``capacity()``, ``submit(job)``, ``wait(handles)``, ``probe(...)``,
``cancel()`` and ``close(terminate)``; :func:`make_backend` picks one.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from swarmcomm.campaign.work import BatchJob, probe_worker, run_batch
from swarmcomm.config import ConfigError

__all__ = ["make_backend", "default_workers", "check_scheduler", "WorkerLost", "DASK_RETRIES",
           "DASK_CONNECT_TIMEOUT", "DASK_PROBE_TIMEOUT"]

#: Dask retries of a batch task that raised (run_batch itself never raises for a trial).
DASK_RETRIES = 2
#: How long to try reaching a Dask scheduler.
DASK_CONNECT_TIMEOUT = "15s"
#: Seconds to wait for a scheduler's port to accept a connection, before the Dask handshake:
#: a wrong address is refused at once, not after the handshake's retries.
DASK_PROBE_TIMEOUT = 5.0
#: The default port of a Dask scheduler (an address without one).
DASK_PORT = 8786

class WorkerLost(Exception):
    """The process running a batch died (the batch is re-queued)."""


class _Inline:
    """Runs batches in the driver's process, one at a time."""

    name = "inline"

    def __init__(self) -> None:
        self.workers = 0
        self._queue: deque[BatchJob] = deque()

    def capacity(self) -> int:
        return 1

    def submit(self, job: BatchJob) -> Any:
        self._queue.append(job)
        return job

    def probe(self, *args: Any) -> dict[str, dict[str, Any]]:
        return {"this process": probe_worker(*args)}

    def wait(self, handles: Sequence[Any]) -> list[tuple[Any, Any]]:
        job = self._queue.popleft()
        return [(job, run_batch(job))]

    def cancel(self) -> None:
        self._queue.clear()

    def refuse(self, worker: str, why: str) -> None:
        raise ConfigError(why, field="scheduler")

    def close(self, terminate: bool) -> None:
        return None


def _worker_init(driver: int) -> None:
    """Pool workers leave Ctrl-C to the driver, which stops them, and exit on their own when
    the driver has died (killed by the OOM killer, say), however it died."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_driver, args=(driver,), daemon=True,
                     name="swarmcomm-driver-watch").start()


#: Seconds between a worker's checks that its driver is alive.
DRIVER_WATCH_INTERVAL = 0.5


def driver_alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, killed but not yet reaped, does not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    except OSError:  # no /proc (macOS): signal 0 only tells whether the pid exists
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True
    return stat.rsplit(")", 1)[-1].split()[0] not in ("Z", "X")


def _watch_driver(pid: int) -> None:
    # A worker is a child of the forkserver, not of the driver, so the parent's death signal
    # (PR_SET_PDEATHSIG) would not reach it: watch the driver itself. Once the workers are
    # gone, the forkserver and the resource tracker see their pipes close and exit too.
    while driver_alive(pid):
        time.sleep(DRIVER_WATCH_INTERVAL)
    os._exit(3)


def _mp_context() -> multiprocessing.context.BaseContext:
    if sys.platform != "win32" and "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["swarmcomm.campaign.work"])
        return ctx
    return multiprocessing.get_context("spawn")


_NO_START = (
    "the local worker processes died before finishing any batch. A script that runs a "
    "campaign must guard it with `if __name__ == \"__main__\":` (the workers import the "
    "main module); a worker killed for lack of memory also ends here")


class _LocalPool:
    """A process pool; restarted if a worker process dies."""

    name = "local"

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._ctx = _mp_context()
        self._generation = 0
        self._finished = 0  # batches finished by the current pool
        # Workers answered the probe: they can start, so a pool that breaks later lost a
        # worker (killed), whether or not a batch had finished; its batches are re-queued.
        self._started = False
        self._pool = self._new_pool()
        self._born: dict[cf.Future, int] = {}

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=self._ctx,
                                      initializer=_worker_init, initargs=(os.getpid(),))

    def capacity(self) -> int:
        return 2 * self.workers

    def probe(self, *args: Any) -> dict[str, dict[str, Any]]:
        futures = [self._pool.submit(probe_worker, *args) for _ in range(self.workers)]
        try:
            answers = {f"local worker {i + 1}": f.result() for i, f in enumerate(futures)}
        except cf.process.BrokenProcessPool:
            raise ConfigError(_NO_START) from None
        self._started = True
        return answers

    def submit(self, job: BatchJob) -> cf.Future:
        try:
            fut = self._pool.submit(run_batch, job)
        except cf.process.BrokenProcessPool:
            # A worker died after the last wait() returned: the batches it held come back as
            # lost from wait(); this one goes to a fresh pool.
            if not (self._finished or self._started):
                raise ConfigError(_NO_START) from None
            self._restart()
            fut = self._pool.submit(run_batch, job)
        self._born[fut] = self._generation
        return fut

    def wait(self, handles: Sequence[cf.Future]) -> list[tuple[Any, Any]]:
        done, _ = cf.wait(handles, return_when=cf.FIRST_COMPLETED)
        out: list[tuple[Any, Any]] = []
        for fut in done:
            born = self._born.pop(fut)
            try:
                out.append((fut, fut.result()))
                self._finished += born == self._generation
            except cf.process.BrokenProcessPool as err:
                if born == self._generation:
                    if not (self._finished or self._started):
                        raise ConfigError(_NO_START) from None
                    self._restart()
                out.append((fut, WorkerLost(f"worker process died: {err}")))
            except Exception as err:
                out.append((fut, err))
        return out

    def refuse(self, worker: str, why: str) -> None:
        # Every local worker runs this installation: none is left that would do better (the
        # package changed on disk while the campaign ran, for example).
        raise ConfigError(f"{why}; every local worker runs the same installation, so the "
                          "run stops", field="scheduler")

    def _restart(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._generation += 1
        self._finished = 0
        self._pool = self._new_pool()

    def cancel(self) -> None:
        for fut in self._born:
            fut.cancel()

    def close(self, terminate: bool) -> None:
        if not terminate:
            self._pool.shutdown(wait=True)
            return
        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            with contextlib.suppress(Exception):
                proc.terminate()
        for proc in procs:
            with contextlib.suppress(Exception):
                proc.join(5)


def _worker_version() -> str:
    import swarmcomm

    return swarmcomm.__version__


def check_scheduler(address: Any) -> str:
    """A Dask scheduler address, checked before anything is created: its form (a scheme
    dask.distributed knows, ``HOST:PORT``) and, for the network schemes, that something
    listens on the port (:data:`DASK_PROBE_TIMEOUT`); :class:`ConfigError` otherwise.

    Returns
    -------
    str
        The address, stripped.
    """
    import socket

    if not isinstance(address, str) or not address.strip():
        raise ConfigError(f"--scheduler must be an address tcp://HOST:PORT, got {address!r}",
                          field="scheduler")
    text = address.strip()
    try:
        from distributed.comm.addressing import parse_address, parse_host_port
        from distributed.comm.registry import backends
    except ImportError as err:  # pragma: no cover - a dependency of the package
        raise ConfigError(f"--scheduler needs dask.distributed ({err})",
                          field="scheduler") from None
    try:
        scheme, loc = parse_address(text, strict=False)  # no scheme: tcp
    except (TypeError, ValueError) as err:
        raise ConfigError(f"--scheduler {text}: not an address ({err}); give tcp://HOST:PORT",
                          field="scheduler") from None
    if scheme not in backends:
        raise ConfigError(f"--scheduler {text}: unknown scheme '{scheme}' (known: "
                          f"{', '.join(sorted(backends))}); give tcp://HOST:PORT",
                          field="scheduler")
    if scheme in ("tcp", "tls", "ws", "wss"):
        try:
            host, port = parse_host_port(loc, default_port=DASK_PORT)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"--scheduler {text}: not HOST:PORT ({err})",
                              field="scheduler") from None
        if not host or not 0 < int(port) < 65536:
            raise ConfigError(f"--scheduler {text}: needs a host and a port from 1 to 65535",
                              field="scheduler")
        try:
            socket.create_connection((host, int(port)), timeout=DASK_PROBE_TIMEOUT).close()
        except OSError as err:  # refused, unknown host, timed out ...
            why = err.strerror or str(err) or type(err).__name__
            raise ConfigError(f"cannot reach the Dask scheduler at {text}: {why}",
                              field="scheduler") from None
    if scheme == "tcp":
        # Something listens: ask it who it is. A server that is no Dask scheduler (a web
        # server on that port) would keep the client's handshake waiting for ever.
        reply = _identity(text, DASK_PROBE_TIMEOUT)
        if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
            raise ConfigError(f"{text} is not a Dask scheduler (it answered "
                              f"{str(reply)[:80]!r})", field="scheduler")
    return text


def _identity(address: str, timeout: float) -> Any:
    """The ``identity`` reply of the Dask server at ``address``, within ``timeout`` seconds
    in all (connection and handshake); :class:`ConfigError` when none comes."""
    import asyncio

    from distributed.comm import connect

    async def ask() -> Any:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    def in_thread() -> Any:  # a loop of its own: the caller's may be running (a notebook)
        return asyncio.run(asyncio.wait_for(ask(), timeout))

    with cf.ThreadPoolExecutor(1) as pool:
        try:
            return pool.submit(in_thread).result(timeout + 5)
        except Exception as err:  # noqa: BLE001 - timeout, closed comm, protocol error ...
            why = str(err) or type(err).__name__
            raise ConfigError(f"the server at {address} does not answer as a Dask scheduler "
                              f"within {timeout:g} s ({why})", field="scheduler") from None


class _Dask:
    """An existing dask.distributed cluster, reached through its scheduler."""

    name = "dask"

    def __init__(self, address: str, retries: int = DASK_RETRIES) -> None:
        try:
            from distributed import Client, as_completed
        except ImportError as err:  # pragma: no cover - a dependency of the package
            raise ConfigError(f"--scheduler needs dask.distributed ({err})",
                              field="scheduler") from None
        self.address = address = check_scheduler(address)
        self.retries = retries
        made: list[Any] = []

        class _Tracked(Client):
            # Keeps the client a failed constructor leaves, so that it is closed here: left to
            # the garbage collector, its __del__ waits 30 s and prints a traceback.
            def start(self, **kwargs: Any) -> Any:
                made.append(self)
                return super().start(**kwargs)

        try:
            self.client = _Tracked(address, timeout=DASK_CONNECT_TIMEOUT, set_as_default=False)
        except Exception as err:  # noqa: BLE001 - OSError, TimeoutError, ValueError ...
            for client in made:
                with contextlib.suppress(Exception):
                    client.close(timeout=2)
            raise ConfigError(f"cannot reach the Dask scheduler at {address}: {err}",
                              field="scheduler") from None
        self._check_workers()
        self._threads = self._count_threads()
        self._counted = time.monotonic()
        self._live: set[Any] = set()
        self._refused: set[str] = set()  # workers whose code differs from the driver's
        self._completed = as_completed(loop=self.client.loop)

    @property
    def workers(self) -> int:
        return self._threads

    def _check_workers(self) -> None:
        from swarmcomm import __version__

        try:
            versions = self.client.run(_worker_version)
        except Exception as err:
            self.client.close()
            raise ConfigError(f"swarmcomm cannot be imported on the Dask workers of "
                              f"{self.address}: {err}", field="scheduler") from None
        other = {addr: v for addr, v in versions.items() if v != __version__}
        if other:
            self.client.close()
            addr, v = next(iter(other.items()))
            raise ConfigError(f"Dask worker {addr} runs swarmcomm {v}, the driver "
                              f"{__version__}: install the same version everywhere",
                              field="scheduler")

    def probe(self, *args: Any) -> dict[str, dict[str, Any]]:
        try:
            return dict(self.client.run(probe_worker, *args))
        except Exception as err:
            raise ConfigError(f"cannot ask the Dask workers of {self.address} what they know: "
                              f"{err}", field="scheduler") from None

    def _count_threads(self) -> int:
        return int(sum(self.client.nthreads().values()))

    def capacity(self) -> int:
        if time.monotonic() - self._counted > 10:  # the cluster may grow or shrink
            self._threads, self._counted = self._count_threads(), time.monotonic()
        return max(4, 2 * self._threads)

    def refuse(self, worker: str, why: str) -> None:
        self._refused.add(worker)
        if not self._allowed():
            raise ConfigError(f"{why}; no worker with the driver's code is left",
                              field="scheduler")

    def _allowed(self) -> list[str]:
        return [w for w in self.client.scheduler_info()["workers"] if w not in self._refused]

    def submit(self, job: BatchJob) -> Any:
        if self._refused:  # keep batches off workers that run other code
            allowed = self._allowed()
            if not allowed:
                raise ConfigError("no Dask worker with the driver's code is left",
                                  field="scheduler")
            fut = self.client.submit(run_batch, job, pure=False, retries=self.retries,
                                     workers=allowed, allow_other_workers=False)
        else:
            fut = self.client.submit(run_batch, job, pure=False, retries=self.retries)
        self._live.add(fut)
        self._completed.add(fut)
        return fut

    def wait(self, handles: Sequence[Any]) -> list[tuple[Any, Any]]:
        done = [next(self._completed)] + self._completed.next_batch(block=False)
        out: list[tuple[Any, Any]] = []
        for fut in done:
            self._live.discard(fut)
            try:
                out.append((fut, fut.result()))
            except Exception as err:  # KilledWorker (died too often), cancellation ...
                out.append((fut, err))
        return out

    def cancel(self) -> None:
        with contextlib.suppress(Exception):
            self.client.cancel(list(self._live))
        self._live.clear()

    def close(self, terminate: bool) -> None:
        if terminate:
            self.cancel()
        with contextlib.suppress(Exception):
            self.client.close()


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def make_backend(workers: int | None, scheduler: str | None) -> Any:
    if scheduler is not None:
        return _Dask(scheduler)
    n = default_workers() if workers is None else workers
    return _Inline() if n == 0 else _LocalPool(n)
