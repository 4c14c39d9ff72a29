r"""Parameter sweeps: a grid of scenario or controller parameters (and seeds) over one scenario.

A sweep is a scenario file plus *axes*. Each axis is a name and a list of values; the points are
the cartesian product of the axes, the first axis varying slowest. An axis name is either

- a bare controller parameter (``K``, ``B``, ``L``, ``F``, ``H``, ``gamma``, ``strategy``, ``Tt``): the
  value, a scalar, is given to that parameter of every selected controller that accepts it (all
  of the scenario's controllers by default, or the one named by ``controller=``), over all the
  compared joints; or
- a key path into the scenario document (``duration``, ``power_cuts[0].end``, ``controllers[1].H``,
  ``segments[0].period``, ``controllers[0].F[1]``), whose value is replaced.

Every point is the scenario file's TOML document (read with :mod:`tomllib`) with the axes'
values written into a deep copy, validated by :func:`psmc_sim.scenario.parse.parse_scenario` exactly
as a file would be, so a bad point raises the same :class:`~psmc_sim.scenario.parse.ScenarioError`,
followed by the point's values, e.g. ``controllers[2].H[0]: must be >= 0 [s], got -0.1
(sweep point 0: H=-0.1)``. All points are validated before anything is simulated.

Each controller of each point gets a label that names the values of the axes that act on it:
``"PSMC H=0.25"`` (the default label already derives from H), ``"PSMC H=0.2 F=40"``,
``"TL-PID duration=5"``. A controller that no axis acts on keeps its label, so each point's
labels are unique and a controller's line can be followed across points.

Memory stays bounded whatever the number of runs: the runs (point-major, then controller) go
through :func:`psmc_sim.sim.loop.simulate_many` in chunks; after each chunk only the metric rows
of :func:`psmc_sim.analysis.metrics.summarize` are kept, and the time series are written (optionally
decimated) under ``series/`` or dropped.

Distributed sweeps use Dask (:func:`run_sweep` with ``scheduler=``): each chunk is one task
whose arguments are plain data (the scenario file's path and the point documents as dicts), and
which returns its metric rows, so the same function :func:`simulate_chunk` produces the rows
locally and on a cluster and the two tables are identical, row for row. Dask rather than Ray
because ``dask[distributed]`` is pure-Python wheels on PyPI that install on any Python 3.11
platform without a compiler or a matching binary wheel; ``distributed.LocalCluster`` starts a
scheduler and workers in-process (``processes=False``) with no network access, which is how the
tests exercise the very code path a real cluster runs; and a task is an ordinary function call
on picklable arguments, with no actor model or object store to set up. Ray ships large
platform-specific binary wheels that trail new Python releases and starts a multi-process
runtime (raylet, GCS) even for a local test. Dask is an optional extra, imported only when a
scheduler is given.

Outputs (:func:`write_sweep`): ``sweep.csv`` and ``SWEEP.md`` (one row per point, controller
and joint: the point, the swept values, the controller's label, joint, status and the metrics of
:data:`psmc_sim.analysis.metrics.METRIC_COLUMNS`), and one figure per metric of :data:`PLOT_METRICS`
against the first axis (on a log scale when its values are positive and span more than a
decade), all written atomically. The same sweep gives the same files, byte for
byte: the tables hold no dates or timings.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import io
import itertools
import json
import math
import re
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from psmc_sim.analysis.metrics import METRIC_COLUMNS, summarize
from psmc_sim.analysis.tables import cell
from psmc_sim.errors import InputError
from psmc_sim.results.io import write_text
from psmc_sim.results.run import SERIES, RunResult, save_run
from psmc_sim.scenario.parse import CONTROLLER_TYPES, Scenario, ScenarioError, load_scenario, parse_scenario
from psmc_sim.sim.loop import simulate_many
from psmc_sim.viz.style import LINE_STYLES, run_color
from psmc_sim.workflows.defaults import DEFAULT_CHUNK, PLOT_METRICS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "CONTROLLER_PARAMS",
    "DEFAULT_CHUNK",
    "MAX_AXIS_VALUES",
    "MAX_RUNS",
    "PLOT_METRICS",
    "Axis",
    "Point",
    "Sweep",
    "SweepError",
    "SweepResult",
    "build_sweep",
    "decimated",
    "parse_axis",
    "parse_key_path",
    "parse_values",
    "plot_metric",
    "run_sweep",
    "set_key",
    "simulate_chunk",
    "sweep_csv",
    "sweep_markdown",
    "write_sweep",
]

#: Most runs (points x controllers) a sweep may have unless ``max_runs`` (``--max-runs``) allows
#: more: every point is validated and held before the first run, about 3 ms and 10 kB each.
MAX_RUNS = 100_000
#: Most values one axis may have (``COUNT`` of ``START:STOP:COUNT``), whatever ``max_runs`` is.
MAX_AXIS_VALUES = 1_000_000
#: Bare parameter names, the union of :data:`psmc_sim.scenario.parse.CONTROLLER_TYPES` in file order.
CONTROLLER_PARAMS: tuple[str, ...] = tuple(dict.fromkeys(p for ps in CONTROLLER_TYPES.values() for p in ps))

# Units of swept values, by the last name of the key path (files speak deg, s, N·m).
_UNITS = {
    "K": "N·m/rad", "B": "N·m·s/rad", "L": "N·m/(rad·s)", "F": "N·m", "H": "s", "gamma": "-", "Tt": "s",
    "hold_H": "s", "duration": "s", "control_period": "s", "settle": "s", "seed": "-",
    "t": "s", "start": "s", "end": "s", "period": "s", "by": "deg", "to": "deg",
    "amplitude": "deg", "phase": "deg", "offset": "deg", "torque": "N·m", "force": "N",
    "band": "fraction of move", "window": "s", "steady": "s",
}  # fmt: skip
_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_KEY_PATH = re.compile(rf"{_NAME}(\[\d+\])*(\.{_NAME}(\[\d+\])*)*")
_TOKEN = re.compile(rf"({_NAME})|\[(\d+)\]")
_INT = re.compile(r"[+-]?\d+")
_CTRL_PATH = re.compile(r"controllers\[(\d+)\]\.(.+)")

Progress = Callable[[int, int], None]
#: One point's share of a chunk: (point index, swept values, point document, controller indices).
ChunkRun = tuple[int, tuple[Any, ...], dict[str, Any], list[int]]


class SweepError(InputError):
    """A sweep specification that cannot be used; the message is one line for the CLI."""


# --------------------------------------------------------------------------------------------
# Axes: NAME=VALUES on the command line.


@dataclass(frozen=True)
class Axis:
    """One swept quantity.

    Attributes:
        name: A bare controller parameter (``"H"``) or a canonical key path
            (``"power_cuts[0].end"``, ``"controllers[1].H"``, ``"seed"``).
        values: The values, in order; numbers in the file's units (deg, s, N·m), or strings.
        targets: Indices of the controllers a bare name acts on (set by :func:`build_sweep`);
            ``None`` until then and for key paths.
    """

    name: str
    values: tuple[Any, ...]
    targets: tuple[int, ...] | None = None

    @property
    def bare(self) -> bool:
        """Whether the name is a bare controller parameter rather than a key path."""
        return self.name in CONTROLLER_PARAMS

    @property
    def unit(self) -> str:
        """The unit of the values (``"s"``, ``"N·m"``, ...), ``""`` if unknown."""
        last = [t for t in parse_key_path(self.name) if isinstance(t, str)][-1]
        return _UNITS.get(last, "")

    @property
    def title(self) -> str:
        """Name with unit, for table headers and axis labels: ``"H [s]"``."""
        return f"{self.name} [{self.unit}]" if self.unit else self.name


def _number(text: str, what: str, spec: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise SweepError(f"--param {spec}: {what} must be a number, got {text!r}") from None
    if not math.isfinite(x):
        raise SweepError(f"--param {spec}: {what} must be finite, got {text!r}")
    return x


def _scalar(text: str) -> Any:
    """A list element: an integer, a float, true/false, or else a string (e.g. a joint name)."""
    if _INT.fullmatch(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        pass
    if text in ("true", "false"):
        return text == "true"
    return text


def parse_values(spec: str, name: str = "") -> tuple[Any, ...]:
    """Values of an axis from ``START:STOP:COUNT`` or ``V1,V2,...`` (or a single value).

    ``START:STOP:COUNT`` is ``numpy.linspace(START, STOP, COUNT)``, both ends included, rounded
    to 12 significant digits so that ``0.05:0.8:16`` gives 0.15 and not 0.15000000000000002;
    when START and STOP are integers and every value is whole, the values are integers (seeds).

    Args:
        spec: The text after ``NAME=``.
        name: The axis name, for error messages.

    Raises:
        SweepError: the text is not a range or a list, or a value repeats.
    """
    where = f"{name}={spec}" if name else spec
    if ":" in spec:
        fields = spec.split(":")
        if len(fields) != 3:
            raise SweepError(
                f"--param {where}: a range is START:STOP:COUNT (COUNT values, both ends included), "
                f"got {len(fields)} fields"
            )
        a = _number(fields[0], "START", where)
        b = _number(fields[1], "STOP", where)
        if not _INT.fullmatch(fields[2]) or len(fields[2]) > 12 or int(fields[2]) < 2:
            raise SweepError(f"--param {where}: COUNT must be an integer >= 2, got {_fmt_text(fields[2])}")
        if int(fields[2]) > MAX_AXIS_VALUES:  # checked before the values are made
            raise SweepError(f"--param {where}: COUNT {int(fields[2])} is above the limit of {MAX_AXIS_VALUES} values")
        xs = [float(f"{x:.12g}") for x in np.linspace(a, b, int(fields[2]))]
        if _INT.fullmatch(fields[0]) and _INT.fullmatch(fields[1]) and all(x.is_integer() for x in xs):
            values: list[Any] = [int(x) for x in xs]
        else:
            values = xs
    else:
        values = []
        for i, item in enumerate(spec.split(","), start=1):
            item = item.strip()
            if not item:
                raise SweepError(f"--param {where}: empty value at position {i}")
            values.append(_scalar(item))
        if len(values) > MAX_AXIS_VALUES:
            raise SweepError(f"--param {name}: {len(values)} values, above the limit of {MAX_AXIS_VALUES}")
    seen: set[tuple[type, Any]] = set()  # linear time: a grid of 10^5 values is checked at once
    for v in values:
        key = (float, float(v)) if isinstance(v, int | float) and not isinstance(v, bool) else (type(v), v)
        if key in seen:
            raise SweepError(f"--param {where}: value {_fmt(v)} is listed twice")
        seen.add(key)
    return tuple(values)


def _fmt_text(text: str) -> str:
    """``text`` quoted for a message, cut to 40 characters."""
    return repr(text) if len(text) <= 40 else repr(text[:37] + "...")


def parse_key_path(key: str) -> list[str | int]:
    """``"power_cuts[0].end"`` -> ``["power_cuts", 0, "end"]``.

    Raises:
        SweepError: the text is not names joined by dots with optional ``[index]``.
    """
    if not _KEY_PATH.fullmatch(key):
        raise SweepError(
            f"--param {key!r}: not a parameter name or key path "
            "(expected e.g. H, duration, power_cuts[0].end, controllers[1].H)"
        )
    return [m.group(1) if m.group(1) else int(m.group(2)) for m in _TOKEN.finditer(key)]


def _canonical(tokens: Sequence[str | int]) -> str:
    return "".join(f"[{t}]" if isinstance(t, int) else (f".{t}" if i else t) for i, t in enumerate(tokens))


def parse_axis(text: str) -> Axis:
    """An axis from the command line's ``NAME=VALUES``.

    Args:
        text: e.g. ``"H=0.05:0.8:16"``, ``"F=20,30,40"``, ``"power_cuts[0].end=2:3:5"``.

    Raises:
        SweepError: no ``=``, a bad name or bad values (the message says which).
    """
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not name or not spec.strip():
        raise SweepError(f"--param {text!r}: expected NAME=VALUES (e.g. H=0.05:0.8:16 or H=0.1,0.2,0.4)")
    tokens = parse_key_path(name)
    if tokens[-1] == "label":
        raise SweepError(f"--param {name}: labels are set by the sweep (each names its point)")
    canonical = _canonical(tokens)
    return Axis(canonical, parse_values(spec.strip(), canonical))


def set_key(doc: dict[str, Any], key: str, value: Any, path: Path | str = "") -> None:
    """Set the value at a key path of a scenario document, in place.

    Missing tables on the way are created (``metrics.band`` in a file without ``[metrics]``);
    arrays must already hold the index. Keys the scenario format does not know are left for
    :func:`~psmc_sim.scenario.parse.parse_scenario` to refuse, with its "did you mean".

    Raises:
        ScenarioError: an index into a missing array, past its end, or into a value that is
            not an array or table.
    """
    tokens = parse_key_path(key)
    node: Any = doc
    for n, tok in enumerate(tokens):
        here = _canonical(tokens[: n + 1])
        last = n == len(tokens) - 1
        nxt = None if last else tokens[n + 1]
        if isinstance(tok, str):
            if not isinstance(node, dict):
                raise ScenarioError(path, _canonical(tokens[:n]), f"is not a table, cannot set '{tok}' in it")
            if last:
                node[tok] = value
            elif tok not in node:
                if isinstance(nxt, int):
                    raise ScenarioError(path, here, f"the scenario has no {tok} to index")
                node[tok] = {}
            if not last:
                node = node[tok]
        else:
            if not isinstance(node, list):
                raise ScenarioError(path, _canonical(tokens[:n]), f"is not an array, cannot index [{tok}] in it")
            if tok >= len(node):
                raise ScenarioError(path, here, f"index out of range: the scenario has {len(node)}")
            if last:
                node[tok] = value
            else:
                node = node[tok]


def _fmt(v: Any) -> str:
    """A swept value as text: ``0.25``, ``40``, ``true``, ``conditional``."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


# --------------------------------------------------------------------------------------------
# The sweep: axes resolved against a scenario, one validated document per point.


@dataclass(frozen=True)
class Point:
    """One grid point.

    Attributes:
        index: Position in the sweep (0-based; the first axis varies slowest).
        values: One value per axis.
        doc: The point's scenario document (TOML types only), with every controller labelled.
        labels: The controllers' labels at this point, in file order.
    """

    index: int
    values: tuple[Any, ...]
    doc: dict[str, Any]
    labels: tuple[str, ...]


@dataclass(frozen=True)
class Sweep:
    """A validated sweep of one scenario file.

    Attributes:
        path: The scenario file (absolute; relative paths in it resolve against its folder).
        source: The file as the user named it (for the report).
        name: The scenario's name.
        description: The scenario's description.
        duration: The base scenario's run length [s].
        axes: The axes, the first varying slowest; seeds, when swept, are the last.
        points: Every point, in order.
        stems: Per controller, its label without the swept values (legends).
        labels: Per controller, its label in the file (what ``controller=`` names).
        controllers: Per controller, its type (``"PSMC"``, ...).
    """

    path: Path
    source: str
    name: str
    description: str
    duration: float
    axes: tuple[Axis, ...]
    points: tuple[Point, ...]
    stems: tuple[str, ...]
    labels: tuple[str, ...]
    controllers: tuple[str, ...]

    @property
    def n_runs(self) -> int:
        """Runs in the sweep: points times controllers."""
        return len(self.points) * len(self.stems)

    def acts_on(self, axis: Axis, controller: int) -> bool:
        """Whether ``axis`` changes controller ``controller`` (scenario-level axes change all)."""
        return _acts_on(axis, controller)

    def token(self, axis: Axis) -> str:
        """The axis's name as it appears in labels: ``"H"``, ``"F[1]"``, ``"duration"``."""
        return _token(axis)


def _acts_on(axis: Axis, controller: int) -> bool:
    if axis.targets is not None:
        return controller in axis.targets
    m = _CTRL_PATH.fullmatch(axis.name)
    return m is None or int(m.group(1)) == controller


def _token(axis: Axis) -> str:
    m = _CTRL_PATH.fullmatch(axis.name)
    return m.group(2) if m else axis.name


def _doc_bytes(doc: Mapping[str, Any]) -> bytes:
    """Canonical bytes of a point document: its scenario hash identifies the point."""
    return json.dumps(doc, sort_keys=True, default=str).encode()


def _parse_point(doc: Mapping[str, Any], path: Path) -> Scenario:
    return parse_scenario(doc, path, source=_doc_bytes(doc))


def _targets(axis: Axis, base: Scenario, controller: str | None) -> tuple[int, ...]:
    """Controllers a bare parameter name acts on; refuses a name no selected controller takes."""
    labels = [c.label for c in base.controllers]
    if controller is not None:
        i = labels.index(controller)
        takes = CONTROLLER_TYPES[base.controllers[i].type]
        if axis.name not in takes:
            raise SweepError(
                f"--param {axis.name}: controller '{controller}' ({base.controllers[i].type}) has no "
                f"parameter {axis.name} (it takes {', '.join(takes)})"
            )
        return (i,)
    found = tuple(i for i, c in enumerate(base.controllers) if axis.name in CONTROLLER_TYPES[c.type])
    if not found:
        raise SweepError(
            f"--param {axis.name}: no controller of {base.path.name} takes {axis.name} "
            f"(its controllers: {', '.join(repr(lab) for lab in labels)})"
        )
    return found


def _set_paths(axis: Axis) -> list[tuple[str | int, ...]]:
    if axis.targets is not None:
        return [("controllers", i, axis.name) for i in axis.targets]
    return [tuple(parse_key_path(axis.name))]


def _check_overlap(axes: Sequence[Axis]) -> None:
    """Refuse two axes that set the same value (or one a part of the other's)."""
    for a, b in itertools.combinations(axes, 2):
        for pa in _set_paths(a):
            for pb in _set_paths(b):
                n = min(len(pa), len(pb))
                if pa[:n] == pb[:n]:
                    raise SweepError(f"--param {a.name} and --param {b.name} both set {_canonical(pa[:n])}")


def _resolve_axes(
    axes: Sequence[Axis],
    base: Scenario,
    path: Path,
    seeds: int | None,
    controller: str | None,
    max_runs: int = MAX_RUNS,
) -> list[Axis]:
    """The sweep's axes: seeds appended, bare names given their target controllers, checked.

    Raises:
        SweepError: an unknown controller, bad seeds, no axis, an axis given twice, a
            ``controller`` no bare name needs, or two axes setting the same value.
    """
    labels = [c.label for c in base.controllers]
    if controller is not None and controller not in labels:
        raise SweepError(
            f"--controller {controller!r}: {path.name} has no controller labelled so "
            f"(it has: {', '.join(repr(lab) for lab in labels)})"
        )
    axes = list(axes)
    if seeds is not None:
        if seeds < 1:
            raise SweepError(f"--seeds must be >= 1, got {seeds}")
        runs = seeds * len(labels)
        if runs > max_runs:  # before the seeds are listed: --seeds 100000000 would take gigabytes
            raise SweepError(
                f"--seeds {seeds}: {runs} runs ({len(labels)} controllers each), above the limit of {max_runs}; "
                "give --max-runs N to allow more"
            )
        axes.append(Axis("seed", tuple(range(seeds))))
    if not axes:
        raise SweepError("nothing to sweep: give at least one --param NAME=VALUES or --seeds N")
    names = [a.name for a in axes]
    for n in names:
        if names.count(n) > 1:
            raise SweepError(f"--param {n} is given twice")
    if controller is not None and not any(a.bare for a in axes):
        raise SweepError(
            f"--controller selects the controller that bare parameter names ({', '.join(CONTROLLER_PARAMS)}) "
            "act on, and no --param names one"
        )
    axes = [dataclasses.replace(a, targets=_targets(a, base, controller)) if a.bare else a for a in axes]
    _check_overlap(axes)
    return axes


def _stems(base: Scenario, doc: Mapping[str, Any], axes: Sequence[Axis]) -> list[str]:
    """Per controller, its label without the swept values (what each point's label starts with)."""
    raw_ctrls = doc.get("controllers", [])
    stems = []
    for i, spec in enumerate(base.controllers):
        stem = spec.label
        h_swept = any(_acts_on(a, i) and _token(a) == "H" for a in axes)
        if "label" not in raw_ctrls[i] and h_swept and " H=" in stem:
            stem = stem.rsplit(" H=", 1)[0]  # the default label derives from H; the sweep re-adds it
        stems.append(stem)
    return stems


def _point(
    index: int,
    values: tuple[Any, ...],
    doc: dict[str, Any],
    axes: Sequence[Axis],
    stems: Sequence[str],
    labels: Sequence[str],
    path: Path,
) -> Point:
    """One grid point: the document with the values written in and every controller labelled, validated.

    Raises:
        SweepError: two controllers get the same label at this point.
        ScenarioError: the point is not a valid scenario (the message ends with its values).
    """
    n_ctrl = len(stems)
    pdoc = copy.deepcopy(doc)
    for axis, value in zip(axes, values, strict=True):
        if axis.targets is not None:
            for i in axis.targets:
                pdoc["controllers"][i][axis.name] = value
        else:
            set_key(pdoc, axis.name, value, path)
    plabels = []
    for i in range(n_ctrl):
        tokens = [f"{_token(a)}={_fmt(v)}" for a, v in zip(axes, values, strict=True) if _acts_on(a, i)]
        plabels.append(" ".join([stems[i], *tokens]))
    for i, lab in enumerate(plabels):
        j = plabels.index(lab)
        if j != i:
            raise SweepError(
                f"controllers '{labels[j]}' and '{labels[i]}' of {path.name} become the same run "
                f"('{lab}') at every point; sweep one of them with --controller LABEL"
            )
    ctrls = pdoc.get("controllers")
    if isinstance(ctrls, list) and len(ctrls) == n_ctrl and all(isinstance(c, dict) for c in ctrls):
        for c, lab in zip(ctrls, plabels, strict=True):
            c["label"] = lab
    try:
        _parse_point(pdoc, path)
    except ScenarioError as exc:
        where = f"{exc.path}: {exc.key}: " if exc.key else f"{exc.path}: "
        point = ", ".join(f"{a.name}={_fmt(v)}" for a, v in zip(axes, values, strict=True))
        raise ScenarioError(
            exc.path, exc.key, f"{str(exc).removeprefix(where)} (sweep point {index}: {point})"
        ) from None
    return Point(index, tuple(values), pdoc, tuple(plabels))


def build_sweep(
    path: str | Path,
    axes: Sequence[Axis],
    *,
    seeds: int | None = None,
    controller: str | None = None,
    max_runs: int = MAX_RUNS,
) -> Sweep:
    """Resolve axes against a scenario file and validate every point.

    Args:
        path: The scenario file (TOML).
        axes: The swept parameters, e.g. from :func:`parse_axis`.
        seeds: Also sweep the scenario's ``seed`` over ``0 .. seeds-1`` (as the last axis).
        controller: The label (in the file) of the one controller that bare parameter names act
            on; default: every controller that accepts the parameter.
        max_runs: Most runs (points x controllers) allowed; checked before any point is made.

    Returns:
        The sweep, every point validated.

    Raises:
        ScenarioError: the file, or one point, is not a valid scenario (the message names the
            file, the key path and, for a point, the point's values).
        SweepError: the axes do not fit the scenario (unknown controller, a parameter no
            controller takes, two axes setting the same value, labels that would coincide), or
            more than ``max_runs`` runs (the message gives both numbers).
    """
    source = str(path)
    base = load_scenario(path)  # the file itself first, so its errors read exactly as for `run`
    path = Path(path).resolve()
    doc = tomllib.loads(path.read_bytes().decode("utf-8-sig"))  # as load_scenario reads it (BOM allowed)
    labels = [c.label for c in base.controllers]
    axes = _resolve_axes(axes, base, path, seeds, controller, max_runs)
    n_points = math.prod(len(a.values) for a in axes)
    if n_points * len(labels) > max_runs:  # counted, not listed: a grid of 10^9 points is refused at once
        raise SweepError(
            f"the grid has {n_points} points x {len(labels)} controllers = {n_points * len(labels)} runs, above the "
            f"limit of {max_runs}; use fewer values, or give --max-runs N to allow more"
        )
    stems = _stems(base, doc, axes)
    grid = itertools.product(*(a.values for a in axes))
    points = [_point(index, values, doc, axes, stems, labels, path) for index, values in enumerate(grid)]
    return Sweep(
        path=path,
        source=source,
        name=base.name,
        description=base.description,
        duration=base.duration,
        axes=tuple(axes),
        points=tuple(points),
        stems=tuple(stems),
        labels=tuple(labels),
        controllers=tuple(c.type for c in base.controllers),
    )


# --------------------------------------------------------------------------------------------
# Simulating: chunks of runs in, metric rows out.


def decimated(result: RunResult, every: int) -> RunResult:
    """A copy of ``result`` keeping every ``every``-th sample (the first included).

    The metadata records ``"decimate": every``; metrics recomputed from the copy are estimates
    at the coarser sample time, while the sweep's tables always come from the full series.
    """
    if every < 1:
        raise ValueError(f"decimate must be >= 1, got {every}")
    arrays = {name: getattr(result, name)[::every] for name in SERIES}
    return dataclasses.replace(result, **arrays, meta={**result.meta, "decimate": every})


def _series_folder(series_dir: str, point: int) -> Path:
    return Path(series_dir) / f"point{point:04d}"


def simulate_chunk(
    path: str,
    runs: Sequence[ChunkRun],
    axis_names: Sequence[str],
    *,
    nthread: int = 0,
    engine: str = "auto",
    series_dir: str | None = None,
    decimate: int = 1,
    progress: Progress | None = None,
) -> list[dict[str, Any]]:
    """Simulate one chunk of a sweep and return its metric rows (the unit of work of a task).

    Plain data in and out, so that it runs the same in this process and on a Dask worker.

    Args:
        path: The scenario file (for relative paths inside the documents and the name).
        runs: Per point in the chunk: its index, swept values, document, and the indices of
            the controllers to run.
        axis_names: The axes' names, one per swept value (row keys).
        nthread: MuJoCo threads stepping the batch (0: all cores).
        engine: Controller engine of :func:`~psmc_sim.sim.loop.simulate_many`.
        series_dir: If given, each run's time series is written to
            ``series_dir/point<index>/<label>.npz``.
        decimate: Keep every ``decimate``-th sample of the written series.
        progress: Called as ``progress(done, total)`` in runs of this chunk.

    Returns:
        One row per run and compared joint, in the order of ``runs``: ``point``, the swept
        values, ``controller`` (label), ``joint``, ``status``, ``reason`` and the metrics of
        :data:`~psmc_sim.analysis.metrics.METRIC_COLUMNS` [deg, s, deg/s].
    """
    p = Path(path)
    pairs: list[tuple[int, tuple[Any, ...], Scenario, int]] = []
    for index, values, doc, ctrl in runs:
        sc = _parse_point(doc, p)
        pairs += [(index, values, sc, c) for c in ctrl]
    # simulate_many steps together only runs that share model, control period and settle time
    groups: dict[tuple, list[int]] = {}
    for k, (_, _, sc, _) in enumerate(pairs):
        groups.setdefault(sc.batch_key, []).append(k)
    results: list[RunResult | None] = [None] * len(pairs)
    done = 0
    total = len(pairs)
    for members in groups.values():

        def report(d: int, t: int, base: int = done, n: int = len(members)) -> None:
            if progress is not None:
                progress(base + (n * d) // max(t, 1), total)

        batch = [(pairs[k][2], pairs[k][2].controllers[pairs[k][3]]) for k in members]
        out = simulate_many(batch, nthread=nthread, engine=engine, progress=report)
        for k, one in zip(members, out, strict=True):
            results[k] = one
        done += len(members)
    rows: list[dict[str, Any]] = []
    for k, (index, values, _sc, _c) in enumerate(pairs):
        res = results[k]
        assert res is not None
        results[k] = None  # drop each run's series as soon as it is summarized
        summary = summarize(res)
        for joint, metrics in summary["joints"].items():
            rows.append({
                "point": index, **dict(zip(axis_names, values, strict=True)),
                "controller": res.label, "joint": joint, "status": res.status, "reason": res.reason,
                **metrics,
            })  # fmt: skip
        if series_dir is not None:
            save_run(decimated(res, decimate), _series_folder(series_dir, index))
    return rows


@dataclass(frozen=True)
class SweepResult:
    """The outcome of :func:`run_sweep`.

    Attributes:
        rows: One row per point, controller and joint (see :func:`simulate_chunk`).
        diverged: ``"point 3, PSMC H=0.9: diverged at t = ..."`` per diverged run.
    """

    rows: list[dict[str, Any]]
    diverged: list[str]


def _chunks(sweep: Sweep, chunk: int) -> list[list[ChunkRun]]:
    """The runs (point-major, then controller) cut into chunks of ``chunk`` runs."""
    flat = [(pt, c) for pt in sweep.points for c in range(len(sweep.stems))]
    out = []
    for start in range(0, len(flat), chunk):
        part: list[ChunkRun] = []
        for pt, c in flat[start : start + chunk]:
            if part and part[-1][0] == pt.index:
                part[-1][3].append(c)
            else:
                part.append((pt.index, pt.values, pt.doc, [c]))
        out.append(part)
    return out


def run_sweep(
    sweep: Sweep,
    *,
    chunk: int = DEFAULT_CHUNK,
    nthread: int = 0,
    engine: str = "auto",
    series_dir: Path | None = None,
    decimate: int = 1,
    scheduler: str | None = None,
    connect_timeout: float = 10.0,
    progress: Progress | None = None,
) -> SweepResult:
    """Simulate every run of a sweep, ``chunk`` runs at a time, keeping only metric rows.

    Args:
        sweep: From :func:`build_sweep`.
        chunk: Runs simulated together; peak memory grows by about 3 MB per run of 10 s
            (1 kHz) in a chunk, whatever the number of chunks.
        nthread: MuJoCo threads per chunk, here or on each Dask worker (0: all cores).
        engine: Controller engine of :func:`~psmc_sim.sim.loop.simulate_many`.
        series_dir: Write each run's time series under this folder (see :func:`simulate_chunk`);
            with a scheduler it must be a path the workers can write.
        decimate: Keep every ``decimate``-th sample of the written series.
        scheduler: Address of a Dask distributed scheduler (``tcp://host:8786``) to run the
            chunks on; ``None``: in this process.
        connect_timeout: Seconds to wait for the scheduler.
        progress: Called as ``progress(done, total)`` in runs.

    Returns:
        The rows, point-major, then controller, then joint: the same with or without a
        scheduler and whatever the chunk size.

    Raises:
        SweepError: bad chunk or decimation, Dask missing, or the scheduler unreachable.
    """
    if chunk < 1:
        raise SweepError(f"--chunk must be >= 1, got {chunk}")
    if decimate < 1:
        raise SweepError(f"--decimate must be >= 1, got {decimate}")
    chunks = _chunks(sweep, chunk)
    names = [a.name for a in sweep.axes]
    kwargs: dict[str, Any] = {
        "nthread": nthread,
        "engine": engine,
        "series_dir": None if series_dir is None else str(series_dir),
        "decimate": decimate,
    }
    if scheduler is None:
        per_chunk = _run_local(sweep, chunks, names, kwargs, progress)
    else:
        per_chunk = _run_distributed(sweep, chunks, names, kwargs, scheduler, connect_timeout, progress)
    rows = [row for part in per_chunk for row in part]
    diverged = []
    seen = set()
    for r in rows:
        if r["status"] != "ok" and (r["point"], r["controller"]) not in seen:
            seen.add((r["point"], r["controller"]))
            diverged.append(f"point {r['point']}, {r['controller']}: {r['reason']}")
    return SweepResult(rows, diverged)


def _run_local(
    sweep: Sweep,
    chunks: list[list[ChunkRun]],
    names: list[str],
    kwargs: dict[str, Any],
    progress: Progress | None,
) -> list[list[dict[str, Any]]]:
    """The chunks simulated one after the other in this process; their rows, per chunk."""
    total = sweep.n_runs
    per_chunk = []
    done = 0
    for part in chunks:
        n = sum(len(c) for *_, c in part)

        def report(d: int, t: int, base: int = done) -> None:
            if progress is not None:
                progress(base + d, total)

        per_chunk.append(simulate_chunk(str(sweep.path), part, names, progress=report, **kwargs))
        done += n
        if progress is not None:
            progress(done, total)
    return per_chunk


def _run_distributed(
    sweep: Sweep,
    chunks: list[list[ChunkRun]],
    names: list[str],
    kwargs: dict[str, Any],
    scheduler: str,
    timeout: float,
    progress: Progress | None,
) -> list[list[dict[str, Any]]]:
    try:
        # optional extra: only a distributed sweep needs it
        from distributed import Client, as_completed
    except ImportError:
        raise SweepError(
            "--scheduler needs Dask's distributed scheduler, which is not installed (pip install 'dask[distributed]')"
        ) from None
    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, ValueError, TimeoutError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise SweepError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({first})") from None
    with client:
        futures = [client.submit(simulate_chunk, str(sweep.path), part, names, pure=False, **kwargs) for part in chunks]
        index = {f.key: i for i, f in enumerate(futures)}
        sizes = [sum(len(c) for *_, c in part) for part in chunks]
        per_chunk: list[list[dict[str, Any]]] = [[] for _ in chunks]
        done = 0
        try:
            for fut in as_completed(futures, loop=client.loop):  # this client, not a global default
                i = index[fut.key]
                per_chunk[i] = fut.result()
                done += sizes[i]
                if progress is not None:
                    progress(done, sweep.n_runs)
        except ImportError as exc:
            raise SweepError(f"--scheduler {scheduler}: a worker cannot import psmc_sim ({exc})") from None
    return per_chunk


# --------------------------------------------------------------------------------------------
# Tables and figures.


def _columns(sweep: Sweep) -> list[str]:
    return ["point", *(a.name for a in sweep.axes), "controller", "joint", "status", *METRIC_COLUMNS]


def sweep_csv(sweep: Sweep, rows: Sequence[Mapping[str, Any]]) -> str:
    """CSV of the rows: point, swept values, controller, joint, status, metrics.

    Floats at full precision (shortest round-trip form); NaN written as empty; metric
    column names carry their unit (``_deg``, ``_pct``, ``_s``, ``_dps``).
    """
    keys = _columns(sweep)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    for r in rows:
        w.writerow(["" if isinstance(v, float) and math.isnan(v) else v for v in (r[k] for k in keys)])
    return buf.getvalue()


def _describe_axis(sweep: Sweep, axis: Axis) -> str:
    vals = axis.values
    unit = f" {axis.unit}" if axis.unit and axis.unit != "-" else ""
    if len(vals) > 4 and all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
        span = f"{len(vals)} values from {_fmt(vals[0])} to {_fmt(vals[-1])}{unit}"
    else:
        span = ", ".join(_fmt(v) for v in vals) + unit
    if axis.targets is not None:
        on = ", ".join(f"'{sweep.labels[i]}'" for i in axis.targets)
        return f"`{axis.name}` = {span} (on {on})"
    return f"`{axis.name}` = {span}"


def sweep_markdown(sweep: Sweep, rows: Sequence[Mapping[str, Any]], figures: Sequence[Path] = ()) -> str:
    """``SWEEP.md``: what was swept, the figures, the diverged runs and the full table."""
    n_ctrl = len(sweep.stems)
    lines = [
        f"# Sweep of {sweep.name}",
        "",
        f"Scenario `{sweep.source}`" + (f": {sweep.description}" if sweep.description else "") + ".",
        "",
        "Swept: " + "; ".join(_describe_axis(sweep, a) for a in sweep.axes) + ".",
        f"{len(sweep.points)} points × {n_ctrl} controller{'s' if n_ctrl > 1 else ''} = {sweep.n_runs} runs.",
        "",
        "One row per point, controller and joint; metrics are defined in `psmc_sim/analysis/metrics.py` and the "
        "README. `sweep.csv` holds the same table at full precision.",
        "",
    ]
    if figures:
        lines += [f"![{f.stem}]({f.name})" for f in figures] + [""]
    diverged = sorted({(r["point"], r["controller"], r["reason"]) for r in rows if r["status"] != "ok"})
    if diverged:
        lines += [f"Diverged runs ({len(diverged)}):", ""]
        lines += [f"- point {p}, {c}: {why}" for p, c, why in diverged] + [""]
    heads = ["point", *(a.title for a in sweep.axes), "controller", "joint", "status", *METRIC_COLUMNS.values()]
    n_left = 4 + len(sweep.axes)
    lines.append("| " + " | ".join(heads) + " |")
    lines.append("|" + "|".join("---" if i < n_left else "---:" for i in range(len(heads))) + "|")
    for r in rows:
        cells = [str(r["point"]), *(_fmt(r[a.name]) for a in sweep.axes), r["controller"], r["joint"], r["status"]]
        cells += [cell(r[k]) for k in METRIC_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _stat(f: Callable[[np.ndarray], Any], values: np.ndarray) -> float:
    """``f`` over the finite values; NaN (without numpy's all-NaN warning) if there are none."""
    finite = values[np.isfinite(values)]
    return float(f(finite)) if finite.size else math.nan


def plot_metric(sweep: Sweep, rows: Sequence[Mapping[str, Any]], metric: str) -> Figure:
    """One metric against the first axis: a line per controller and joint.

    Further axes that act on a controller give it further lines (their values in the legend);
    swept seeds, and axes that leave a controller unchanged, are summarized as the median with
    the min-max range shaded. Diverged runs are marked with a cross. When
    the first axis is H and the metric the resuming time constant, the line tau = H is drawn
    for reference.

    Args:
        sweep: The sweep.
        rows: Its rows (:attr:`SweepResult.rows`).
        metric: A key of :data:`~psmc_sim.analysis.metrics.METRIC_COLUMNS`.

    Returns:
        The figure (save it with :func:`psmc_sim.viz.figures.save_figure`).
    """
    import matplotlib.pyplot as plt  # here, not at import: the CLI starts faster without it

    import psmc_sim.viz.figures  # noqa: F401  (selects the headless backend)

    x_axis = sweep.axes[0]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in x_axis.values)
    xpos = {v: (float(v) if numeric else float(i)) for i, v in enumerate(x_axis.values)}
    others = [a for a in sweep.axes[1:] if a.name != "seed"]
    labels_at = {pt.index: pt.labels for pt in sweep.points}
    joints = list(dict.fromkeys(r["joint"] for r in rows))
    # line key -> x -> [(y, diverged)] over seeds (and axes that leave the controller unchanged)
    lines: dict[tuple, dict[float, list[tuple[float, bool]]]] = {}
    for r in rows:
        c = labels_at[r["point"]].index(r["controller"])
        # axes that leave this controller unchanged do not split its line
        key = (c, tuple((sweep.token(a), r[a.name]) for a in others if sweep.acts_on(a, c)), r["joint"])
        lines.setdefault(key, {}).setdefault(xpos[r[x_axis.name]], []).append((float(r[metric]), r["status"] != "ok"))

    fig, ax = plt.subplots(figsize=(10, 4.8), layout="constrained")
    colors: dict[tuple, str] = {}
    for (c, ovals, joint), pts in lines.items():
        color = colors.setdefault((c, ovals), run_color(len(colors)))
        style = LINE_STYLES[joints.index(joint) % len(LINE_STYLES)]
        xs = np.array(sorted(pts))
        samples = [np.array([y for y, _ in pts[x]]) for x in xs]  # one value per seed
        ys = [_stat(np.nanmedian, s) for s in samples]
        extra = [f"{token}={_fmt(v)}" for token, v in ovals]
        label = " ".join([sweep.stems[c], *extra]) + f", {joint}"
        ax.plot(xs, ys, style, color=color, lw=1.4, marker="." if len(xs) < 40 else None, label=label)
        if any(s.size > 1 for s in samples):
            lo = [_stat(np.nanmin, s) for s in samples]
            hi = [_stat(np.nanmax, s) for s in samples]
            ax.fill_between(xs, lo, hi, color=color, alpha=0.15, lw=0)
        bad = [(x, y) for x in xs for y, div in pts[x] if div]
        if bad:
            ax.plot(*zip(*bad, strict=True), "x", color=color, ms=7, mew=1.5)
    if metric == "resume_tau_s" and sweep.token(x_axis) == "H" and numeric:
        xs = np.array(sorted(xpos.values()))
        ax.plot(xs, xs, color="0.5", lw=4, alpha=0.35, label="tau = H", zorder=0)
    if not any(np.isfinite(float(r[metric])) for r in rows):
        ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center", va="center", color="0.4")
    if not numeric:
        ax.set_xticks(list(xpos.values()), [_fmt(v) for v in x_axis.values])
    elif _log_scaled(xpos.values()):
        # log-spaced sweeps (a tracking time constant over decades) crowd into one end otherwise
        ax.set_xscale("log")
    ax.set_xlabel(x_axis.title)
    ax.set_ylabel(METRIC_COLUMNS[metric])
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.set_title(f"{sweep.name}: {METRIC_COLUMNS[metric]} against {x_axis.name}", fontsize=11)
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        # beside the axes: with a dozen lines a legend inside hides the curves
        fig.legend(loc="outside right upper", fontsize=8, ncol=1 if len(handles) <= 24 else 2, frameon=False)
    return fig


def _log_scaled(xs: Iterable[float]) -> bool:
    """Whether values are all positive and span more than a decade (then the x axis is logarithmic)."""
    v = list(xs)
    return len(v) > 1 and min(v) > 0 and max(v) > 10 * min(v)


def write_sweep(
    sweep: Sweep,
    rows: Sequence[Mapping[str, Any]],
    out: Path,
    *,
    metrics: Sequence[str] = PLOT_METRICS,
) -> list[Path]:
    """Write ``sweep.csv``, one ``<metric>.png`` per metric, then ``SWEEP.md``, atomically.

    Returns:
        The files written.
    """
    from psmc_sim.viz.figures import save_figure

    out = Path(out)
    csv_path = out / "sweep.csv"
    write_text(csv_path, sweep_csv(sweep, rows))
    figures = [save_figure(plot_metric(sweep, rows, m), out / f"{m}.png") for m in metrics]
    md_path = out / "SWEEP.md"
    write_text(md_path, sweep_markdown(sweep, rows, figures))
    return [csv_path, *figures, md_path]
