"""Figures drawn by a child process, so that matplotlib's import and the drawing overlap the simulation.

A fresh ``psmc-sim run`` spends about as long importing matplotlib and drawing its figure
(0.6-0.7 s on one core) as it spends importing the simulator and simulating, and the run is
single-threaded for most of that time: the second core waits. :func:`figure_worker` starts a
child Python before the simulation, with the parent's interpreter flags and module search path
(so it imports the parent's psmc_sim, matplotlib and numpy, never a file of the working folder);
the child imports matplotlib and the figure code and draws a throw-away text (loading the fonts)
while the parent simulates, then reads one job on its stdin (the runs, pickled), draws the
figures with the parent's own code (:func:`psmc_sim.viz.figures.render_run_figures`) and sends
back each file's bytes. The parent writes the files (atomically, with its own error handling):
the child never writes into the results folder.

The worker can only make a run faster, never different: the bytes are those the parent would
draw, and if the child cannot be started, dies, or answers anything but the files, the parent
draws them itself (:func:`psmc_sim.workflows.outputs.write_figures`). The child runs in a
process group of its own, so a Ctrl-C at the terminal reaches only the parent, which decides
what an interrupt means and kills the child on its way out (:meth:`FigureWorker.abort`). A
parent killed outright closes the child's stdin: an idle child exits at once, a drawing one
when it has drawn (it cannot write anywhere). Its stderr is the parent's, so a matplotlib
warning reaches the user as it would in one process; its stdout is moved to stderr too, and the
answer goes through a descriptor of its own that nothing else writes to.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import subprocess
import sys
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from psmc_sim.results.run import RunResult

__all__ = ["FigureWorker", "figure_worker"]

#: The child's program: the parent's module search path, then the worker module. With ``-P``
#: the child puts no folder of its own (the working folder) in front of that path.
_BOOT = "import sys; sys.path[:] = {path!r}; import runpy; runpy.run_module('psmc_sim.viz.worker', run_name='__main__')"


def _command() -> list[str]:
    """The child's command line: this interpreter, its flags (``-W``, ``-X``, ``-O``...), the parent's path."""
    flags: list[str] = subprocess._args_from_interpreter_flags()  # type: ignore[attr-defined]
    path = [os.fsdecode(p) for p in sys.path if isinstance(p, str | bytes | os.PathLike)]
    return [sys.executable, *flags, "-P", "-c", _BOOT.format(path=path)]


def _files(answer: object, expected: list[str]) -> list[tuple[str, bytes]] | None:
    """The answer's files if it is ``("ok", [(name, bytes), ...])`` with the ``expected`` names, else None."""
    if not (isinstance(answer, tuple) and len(answer) == 2 and answer[0] == "ok" and isinstance(answer[1], list)):
        return None
    files = answer[1]
    if not all(isinstance(f, tuple) and len(f) == 2 and isinstance(f[1], bytes) for f in files):
        return None
    if [f[0] for f in files] != expected:
        return None
    return [(str(name), bytes(data)) for name, data in files]


class FigureWorker:
    """A started child process waiting for one figure job. Use :func:`figure_worker`."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        self._proc = proc
        self._used = False
        self.aborted = False

    def render(
        self,
        results: Sequence[RunResult],
        name: str,
        formats: Sequence[str],
        joints: Sequence[int] | None,
        title: str,
    ) -> list[tuple[str, bytes]] | None:
        """The figure files the child drew, ``(file name, bytes)`` per format, or None if it did not.

        None means: draw them yourself (the child was used already, was aborted, could not be
        reached, died or failed).
        """
        if self._used or self.aborted:
            return None
        self._used = True
        job = {
            "results": list(results), "name": name, "formats": list(formats),
            "joints": None if joints is None else list(joints), "title": title,
        }  # fmt: skip
        proc = self._proc
        assert proc.stdin is not None and proc.stdout is not None
        try:
            pickle.dump(job, proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            proc.stdin.close()
            answer = pickle.load(proc.stdout)
        except Exception:  # whatever went wrong, this process draws instead
            return None  # the child died, answered garbage, or the job could not be sent
        finally:
            self.close()
        return _files(answer, [f"{name}.{fmt}" for fmt in formats])

    def abort(self) -> None:
        """Kill the child now (the caller is being interrupted): :meth:`render` returns None from here on."""
        self.aborted = True
        with contextlib.suppress(OSError):
            self._proc.kill()

    def close(self) -> None:
        """Stop the child and reap it: killed unless it has its job (then it has only to exit)."""
        proc = self._proc
        if not self._used or self.aborted:
            with contextlib.suppress(OSError):
                proc.kill()
        with contextlib.suppress(OSError):
            if proc.stdin is not None and not proc.stdin.closed:
                proc.stdin.close()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:  # it answered, so it only has to exit
            proc.kill()
            proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()


@contextlib.contextmanager
def figure_worker() -> Iterator[FigureWorker | None]:
    """A figure worker for the duration of the block (None if none could be started); stopped at its end.

    On an exception (an interrupt included) the child is killed at once.
    """
    try:
        proc = subprocess.Popen(
            _command(), stdin=subprocess.PIPE, stdout=subprocess.PIPE, close_fds=True, process_group=0
        )
    except (OSError, ValueError):
        yield None
        return
    worker = FigureWorker(proc)
    try:
        yield worker
    except BaseException:
        worker.abort()
        raise
    finally:
        worker.close()


def _serve(stdin: Any, answer_fd: int) -> int:
    """The child: warm up, read one job, draw it, answer on ``answer_fd``. Returns the exit status."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the parent's (another process group)
    from psmc_sim.viz.figures import render_run_figures, warm_up

    warm_up()  # while the parent simulates: matplotlib imported, fonts loaded, first draw paid for
    try:
        job = pickle.load(stdin)
    except EOFError:
        return 0  # the parent had no job for us
    try:
        files = render_run_figures(job["results"], job["name"], job["formats"], job["joints"], job["title"])
    except Exception as exc:  # the parent draws again and reports what goes wrong
        answer: tuple[str, Any] = ("error", f"{type(exc).__name__}: {exc}")
    else:
        answer = ("ok", files)
    with contextlib.suppress(BrokenPipeError), os.fdopen(answer_fd, "wb") as out:
        pickle.dump(answer, out, protocol=pickle.HIGHEST_PROTOCOL)
    return 0


if __name__ == "__main__":
    # The answer gets stdout's descriptor for itself; anything printed goes to stderr.
    _answer_fd = os.dup(sys.stdout.fileno())
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    try:
        status = _serve(sys.stdin.buffer, _answer_fd)
    except BaseException:  # a failed child is a parent drawing for itself, quietly
        status = 1
    # At once, without the interpreter's teardown (0.1 s with matplotlib loaded), which the
    # parent would wait for: the answer is written and flushed.
    sys.stderr.flush()
    os._exit(status)
