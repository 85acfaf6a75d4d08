"""A run's picture drawn by a forked process, which imports matplotlib while the run goes on.

A 10-robot ``asyncmsn run`` spends about a third of its wall time on its picture: importing
matplotlib (about 0.27 s) and drawing (0.12 s), against 0.08 s of simulating. On a machine
with a second core, :meth:`PictureProcess.start` forks before the simulation stack is
imported. The child imports :mod:`asyncmsn.render` (numpy and matplotlib, nothing else) while
the parent imports pandas and scipy, simulates and writes the tables; the parent then works
out what the picture shows (:func:`asyncmsn.scene.final_deployment`: the last sample's
positions, the edges in use, the Voronoi cells, the walls) and sends it through a pipe, and
the child draws ``final_deployment.png``. The file's bytes are those
:func:`asyncmsn.plots.save_final_deployment` writes in process (``tests/test_picture.py``).

Where forking is unavailable or would not help, :meth:`PictureProcess.start` returns
``None`` and the caller draws in process, as before. That is the case with no ``os.fork``
(Windows) or outside Linux (macOS's system libraries are not fork-safe), with one usable
core, with other threads already running (a forked child has only the calling thread), or
with the plotting stack already imported. If the child fails for any reason, the picture is
drawn in process, so an error in drawing is raised where and as it always was.
"""

from __future__ import annotations

import gc
import os
import pickle
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

if TYPE_CHECKING:
    from asyncmsn.result import Result

__all__ = ["PictureProcess"]

_DONE = b"drawn"


def _worth_forking() -> bool:
    """Whether a drawing child can run beside this process, safely and to some gain."""
    return (
        sys.platform.startswith("linux")
        and hasattr(os, "fork")
        and len(os.sched_getaffinity(0)) >= 2
        and threading.active_count() == 1
        and "matplotlib.figure" not in sys.modules
    )


class PictureProcess:
    """A forked child that imports the plotting stack now and draws one picture later.

    Use it as a context manager, or call :meth:`close`: the child ends when its request pipe
    closes, drawn or not, and is waited for.
    """

    def __init__(self, pid: int, requests: int, replies: int) -> None:
        self._pid: int | None = pid
        self._requests: int | None = requests
        self._replies: int | None = replies

    @classmethod
    def start(cls) -> PictureProcess | None:
        """Fork the child for a run's picture, or return ``None`` where it would not help.

        Call it before the simulation stack is imported: the child gets a copy of this
        process, and imports only numpy and matplotlib itself.
        """
        if not _worth_forking():
            return None
        request_read, request_write = os.pipe()
        reply_read, reply_write = os.pipe()
        # Buffered output would otherwise be written twice, once by each process.
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            os.close(request_write)
            os.close(reply_read)
            _serve(request_read, reply_write)
        os.close(request_read)
        os.close(reply_write)
        return cls(pid, request_write, reply_read)

    def draw(self, result: Result, path: Path) -> None:
        """Have the child draw ``result``'s final deployment into ``path``, then end it.

        Draws in this process instead if the child cannot (it has failed, or has been
        stopped); :func:`asyncmsn.plots.save_final_deployment` then raises whatever error
        drawing meets.
        """
        drawn = False
        if self._requests is not None:
            try:
                from asyncmsn.scene import final_deployment

                job = {"path": Path(path), "picture": final_deployment(result)}
                with os.fdopen(self._requests, "wb") as requests:
                    self._requests = None
                    pickle.dump(job, requests, protocol=pickle.HIGHEST_PROTOCOL)
                drawn = _read_all(self._replies) == _DONE
            except Exception:
                # The child has ended (a broken pipe), or working out or handing over the
                # picture failed: whatever the reason, the picture is drawn here, and an error
                # in drawing raised here.
                drawn = False
        self.close()
        if not drawn:
            from asyncmsn.plots import save_final_deployment

            save_final_deployment(result, Path(path))

    def close(self) -> None:
        """End the child (undrawn, if :meth:`draw` was not called) and wait for it."""
        for name in ("_requests", "_replies"):
            descriptor = getattr(self, name)
            if descriptor is not None:
                setattr(self, name, None)
                os.close(descriptor)
        if self._pid is not None:
            pid, self._pid = self._pid, None
            os.waitpid(pid, 0)

    def __enter__(self) -> PictureProcess:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _read_all(descriptor: int | None) -> bytes:
    """Everything the child writes to ``descriptor`` until it closes it."""
    if descriptor is None:
        return b""
    chunks = []
    while chunk := os.read(descriptor, 1 << 16):
        chunks.append(chunk)
    return b"".join(chunks)


def _serve(requests: int, replies: int) -> NoReturn:
    """The child: import the plotting stack, draw the one job it is sent, and exit."""
    status = 1
    try:
        # Ctrl-C is the parent's to handle; this process ends when the parent closes the pipe.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        # As `asyncmsn run` imports its stacks (see cli._collector_paused).
        gc.disable()
        from asyncmsn import render

        gc.freeze()
        gc.enable()
        with os.fdopen(requests, "rb") as pipe:
            job = pickle.load(pipe)
        render.save_final_deployment(job["path"], job["picture"])
        os.write(replies, _DONE)
        status = 0
    except BaseException:
        # Whatever it was (no job sent, a failed import or drawing), the parent sees no
        # reply and draws in process, where the same error is raised with its traceback.
        pass
    finally:
        os._exit(status)
