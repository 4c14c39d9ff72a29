"""Figures drawn by a child process, so that matplotlib's import and the drawing overlap the simulation.

A fresh ``psmc-sim run`` spends about as long importing matplotlib and drawing its figure
(0.6-0.7 s on one core) as it spends importing the simulator and simulating, and the run is
single-threaded for most of that time: the second core waits. :class:`FigureWorker` starts
``python -m psmc_sim.viz.worker`` before the simulation; the child imports matplotlib and the
figure code and draws a throw-away text (loading the fonts) while the parent simulates, then
reads one job on its stdin (the runs, pickled), draws and saves the figures with the same code
as the parent would (:func:`psmc_sim.viz.figures.write_run_figures`, atomically) and answers on
its stdout with the paths written.

The worker can only make a run faster, never different: if the child cannot be started, dies,
or answers anything but the paths, the parent draws the figures itself
(:func:`psmc_sim.workflows.outputs.write_figures`), so an error a user must see (a full disk,
a permission) is raised by the parent's own drawing, as without the worker. The child ignores
Ctrl-C (the parent decides what an interrupt means and kills the child on its way out), and
it exits when its stdin closes, so a parent that is killed leaves nothing running. Its stderr
is the parent's: a matplotlib warning reaches the user as it would in one process.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import subprocess
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from psmc_sim.results.run import RunResult

__all__ = ["FigureWorker", "figure_worker"]

#: The package the child must run: the parent's own (a different copy found first on the
#: child's path, e.g. a checkout in its working folder, makes it decline the job).
_PACKAGE = str(Path(__file__).resolve().parents[1])


def _command() -> list[str]:
    """The child's command line."""
    return [sys.executable, "-m", "psmc_sim.viz.worker"]


class FigureWorker:
    """A started child process waiting for one figure job. Use :func:`figure_worker`."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        self._proc = proc
        self._used = False

    def draw(
        self,
        results: Sequence[RunResult],
        out: Path,
        name: str,
        formats: Sequence[str],
        joints: Sequence[int] | None,
        title: str,
    ) -> list[Path] | None:
        """Have the child draw and save the figures; the paths written, or None if it did not.

        None means: draw them yourself (the child was used already, could not be reached, died
        or failed; whatever it did not finish it removed, as :func:`psmc_sim.results.io.atomic_write` does).
        """
        if self._used:
            return None
        self._used = True
        job = {
            "package": _PACKAGE, "results": list(results), "out": str(out), "name": name,
            "formats": list(formats), "joints": None if joints is None else list(joints), "title": title,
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
        if not (isinstance(answer, tuple) and len(answer) == 2 and answer[0] == "ok"):
            return None
        return [Path(p) for p in answer[1]]

    def close(self) -> None:
        """Stop the child and reap it: killed if it never got a job (it has nothing to save)."""
        proc = self._proc
        if not self._used:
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
        proc = subprocess.Popen(_command(), stdin=subprocess.PIPE, stdout=subprocess.PIPE, close_fds=True)
    except OSError:
        yield None
        return
    worker = FigureWorker(proc)
    try:
        yield worker
    except BaseException:
        proc.kill()
        raise
    finally:
        worker.close()


def _serve(stdin: Any, stdout: Any) -> int:
    """The child: warm up, read one job, draw it, answer. Returns the exit status."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what an interrupt means
    from psmc_sim.viz.figures import warm_up, write_run_figures

    warm_up()  # while the parent simulates: matplotlib imported, fonts loaded, first draw paid for
    try:
        job = pickle.load(stdin)
    except EOFError:
        return 0  # the parent had no job for us
    if job.get("package") != _PACKAGE:  # another copy of psmc_sim than the parent's: decline
        pickle.dump(("error", f"psmc_sim at {_PACKAGE}, not {job.get('package')}"), stdout)
        stdout.flush()
        return 0
    try:
        paths = write_run_figures(
            job["results"], Path(job["out"]), job["name"], job["formats"], job["joints"], job["title"]
        )
    except Exception as exc:  # the parent draws again and reports what goes wrong
        answer: tuple[str, Any] = ("error", f"{type(exc).__name__}: {exc}")
    else:
        answer = ("ok", [str(p) for p in paths])
    pickle.dump(answer, stdout, protocol=pickle.HIGHEST_PROTOCOL)
    stdout.flush()
    return 0


if __name__ == "__main__":
    status = _serve(sys.stdin.buffer, sys.stdout.buffer)
    # At once, without the interpreter's teardown (0.1 s with matplotlib loaded), which the
    # parent would wait for: the figures are saved (written, synced, renamed) and the answer flushed.
    sys.stderr.flush()
    os._exit(status)
