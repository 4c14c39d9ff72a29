"""``psmc-sim robustness``: every claim's verdict over many perturbed plants (issue 11).

The simulated UPJ is built from estimates (``models/motoman_upj/README.md`` marks them "est.").
This study draws ``N`` plants from a distributions file (:data:`DEFAULT_DISTRIBUTIONS`: bounds,
law and the source of each range), and on each plant runs every claim's scenarios and the
record's runs with the gains of Table I unchanged (the controllers do not know the plant
changed). The claims are then evaluated by the report's own code
(:func:`psmc_sim.analysis.claims` claim functions, :func:`psmc_sim.analysis.record.claim_record`),
so a sub-claim's verdict on a plant means what it means in ``REPORT.md``.

A plant is

- a model variant: the MJCF of the nominal model with each link's mass and inertia, each
  joint's armature (reflected rotor inertia), and every joint's frictionloss (Coulomb) and
  damping (viscous) multiplied, written as ``scene.xml`` beside a copy of ``gains.toml``;
- scenario overrides: ``[payload]`` at the flange, ``[sensing]`` (encoder counts, noise, delay).

What differs from the nominal report, and why:

- MJ-PID (MuJoCo's PID actuator) runs are left out: that path has no payload, sensing or delay.
- The sweeps claim 2 reads (AW-PID tunings) are not run per plant: those sub-claims are "not run".
- The record (claim 8) is run in its nominal variant only, trip on, on the plant's own payload
  (the plant already carries a drawn payload); the trip-off runs are not made.

Plants are drawn with ``numpy.random.default_rng([seed, index])``: plant ``i`` is the same
whatever ``N``, the order of evaluation, or the machine (local or Dask). Each plant's runs are
simulated chunk by chunk on the batch engine, written to a temporary folder, evaluated, and
deleted (kept with ``save_series``); only a row of ``plants.csv`` is kept, rewritten atomically
after each plant, so an interrupted study resumes where it stopped.
"""

from __future__ import annotations

import dataclasses
import json
import math
import resource
import shutil
import tempfile
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from psmc_sim.analysis import claims as C
from psmc_sim.analysis.record import DEFAULT_RECORD, claim_record, copy_record, load_record
from psmc_sim.analysis.verdicts import ClaimResult, SubClaim, Verdict
from psmc_sim.errors import FileKeyError, InputError
from psmc_sim.resources import models_dir, scenarios_dir
from psmc_sim.results.io import write_json, write_text
from psmc_sim.results.run import RunResult
from psmc_sim.scenario.parse import scenario_from_dict
from psmc_sim.scenario.spec import Scenario
from psmc_sim.workflows.batch import plan_chunks, simulate_scenarios
from psmc_sim.workflows.interrupts import deferred_interrupts
from psmc_sim.workflows.outputs import write_scenario_results
from psmc_sim.workflows.record import RATED_PAYLOAD, record_runs

#: Where a study keeps what running its plants cost (for a later --resume that runs none).
COST_FILE = "cost.json"

__all__ = [
    "DEFAULT_DISTRIBUTIONS",
    "JOINTS",
    "LAWS",
    "PARAMETERS",
    "Distribution",
    "DistributionError",
    "Plant",
    "RobustnessOutcome",
    "build_plant",
    "draw_plant",
    "evaluate_plant",
    "load_distributions",
    "plant_claims",
    "run_robustness",
    "simulate_and_judge",
    "wilson",
]

#: The shipped distributions, beside the model they perturb.
DEFAULT_DISTRIBUTIONS = models_dir() / "motoman_upj" / "distributions.toml"
#: The nominal model the plants perturb.
NOMINAL_MODEL = models_dir() / "motoman_upj" / "scene.xml"
#: The arm's joints, whose links and drives are perturbed one by one.
JOINTS = ("S", "L", "U", "R", "B", "T")
#: Laws a parameter may be drawn from.
LAWS = ("uniform", "log-uniform", "integer")
#: Every parameter a distributions file may name, with its nominal value (used when left out).
PARAMETERS: dict[str, float] = {
    "payload_mass": 0.0,
    **{f"mass_{j}": 1.0 for j in JOINTS},
    **{f"armature_{j}": 1.0 for j in JOINTS},
    "coulomb": 1.0,
    "viscous": 1.0,
    "encoder_counts": 0.0,
    "noise": 0.0,
    "delay": 0.0,
}
#: Parameters that must be whole numbers (their law must be "integer").
_INTEGER = ("encoder_counts", "delay")
#: The scenarios every plant runs (MJ-PID runs dropped); claim 6 also reads push_pulse, claim 2
#: fig9_awpid_variants.
SCENARIO_NAMES = (
    "fig8_setpoint_H", "fig9_setpoint_compare", "fig9_awpid_variants", "fig10_tracking_powercut",
    "fig11_tracking_compare", "fig12_pid_vs_pd_psmc", "contact_block_release", "push_pulse", "sensing_noise",
    "fig9_estop_large_steps",
)  # fmt: skip
#: Runs stepped together per chunk: bounds a plant's memory to one chunk of series.
_CHUNK_RUNS = 16
_CSV = "plants.csv"


class DistributionError(FileKeyError):
    """A distributions file that cannot be used: one line naming the file and the key."""


@dataclass(frozen=True)
class Distribution:
    """How one parameter is drawn.

    Attributes:
        name: A key of :data:`PARAMETERS`.
        law: One of :data:`LAWS`.
        low, high: Bounds, in ``unit`` (``integer``: both included).
        unit: Its unit (``x``: a multiplier of the nominal value).
        source: Where the range comes from.
    """

    name: str
    law: str
    low: float
    high: float
    unit: str = ""
    source: str = ""

    def draw(self, rng: np.random.Generator) -> float:
        """One value from ``rng``."""
        if self.law == "integer":
            return float(rng.integers(int(self.low), int(self.high), endpoint=True))
        if self.law == "log-uniform":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))


def load_distributions(path: Path | str | None = None) -> tuple[Distribution, ...]:
    """Read and validate a distributions file (:data:`DEFAULT_DISTRIBUTIONS` when None).

    Raises:
        DistributionError: unreadable, unknown parameter or law, bounds not finite or inverted.
    """
    path = Path(path) if path is not None else DEFAULT_DISTRIBUTIONS
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise DistributionError(path, "", f"cannot read the file ({exc.strerror or exc})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DistributionError(path, "", f"not valid TOML ({str(exc).splitlines()[0]})") from None
    extra = sorted(set(doc) - {"parameters"})
    if extra:
        raise DistributionError(path, extra[0], "unknown key (allowed: parameters)")
    params = doc.get("parameters")
    if not isinstance(params, dict) or not params:
        raise DistributionError(path, "parameters", "expected a table of parameter tables")
    out = []
    for name, raw in params.items():
        key = f"parameters.{name}"
        if name not in PARAMETERS:
            raise DistributionError(path, key, f"unknown parameter (known: {', '.join(PARAMETERS)})")
        if not isinstance(raw, dict):
            raise DistributionError(path, key, "expected a table with law, low, high, source")
        bad = sorted(set(raw) - {"law", "low", "high", "unit", "source"})
        if bad:
            raise DistributionError(path, f"{key}.{bad[0]}", "unknown key (allowed: law, low, high, unit, source)")
        law = raw.get("law")
        if law not in LAWS:
            raise DistributionError(path, f"{key}.law", f"expected one of {', '.join(LAWS)}, got {law!r}")
        bounds = []
        for b in ("low", "high"):
            v = raw.get(b)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
                raise DistributionError(path, f"{key}.{b}", f"expected a finite number, got {v!r}")
            bounds.append(float(v))
        lo, hi = bounds
        if lo > hi:
            raise DistributionError(path, f"{key}.low", f"low ({lo:g}) must not exceed high ({hi:g})")
        if law == "log-uniform" and lo <= 0:
            raise DistributionError(path, f"{key}.low", f"a log-uniform law needs low > 0, got {lo:g}")
        if (law == "integer") != (name in _INTEGER):
            want = '"integer"' if name in _INTEGER else '"uniform" or "log-uniform"'
            raise DistributionError(path, f"{key}.law", f"{name} needs law {want}, got {law!r}")
        if law == "integer" and (lo != int(lo) or hi != int(hi)):
            raise DistributionError(path, f"{key}.low", f"an integer law needs whole bounds, got {lo:g} .. {hi:g}")
        if name == "delay" and not (0 <= lo and hi <= 5):
            raise DistributionError(path, f"{key}.high", f"a delay is 0-5 whole samples, got {lo:g} .. {hi:g}")
        if name.startswith(("mass_", "armature_")) or name in ("coulomb", "viscous"):
            if lo <= 0:
                raise DistributionError(path, f"{key}.low", f"a multiplier must be > 0, got {lo:g}")
        if name in ("payload_mass", "noise", "encoder_counts") and lo < 0:
            raise DistributionError(path, f"{key}.low", f"must be >= 0, got {lo:g}")
        if name == "payload_mass" and hi > 20:
            raise DistributionError(path, f"{key}.high", f"a payload is at most 20 kg, got {hi:g}")
        if name == "noise" and hi > 10:
            raise DistributionError(path, f"{key}.high", f"noise is at most 10 deg, got {hi:g}")
        out.append(Distribution(name, law, lo, hi, str(raw.get("unit", "")), str(raw.get("source", ""))))
    return tuple(out)


@dataclass(frozen=True)
class Plant:
    """One drawn plant: its index and every parameter (nominal where not drawn)."""

    index: int
    params: dict[str, float]


def draw_plant(dists: Sequence[Distribution], seed: int, index: int) -> Plant:
    """Plant ``index`` of the study seeded ``seed``: the same whatever else is drawn."""
    rng = np.random.default_rng([seed, index])
    params = dict(PARAMETERS)
    for d in dists:  # file order, so a file is its own fixed draw sequence
        params[d.name] = d.draw(rng)
    return Plant(index, params)


# ----------------------------------------------------------------------------------------------
# Building a plant: model variant + scenario documents


def write_model_variant(params: Mapping[str, float], folder: Path, base: Path | None = None) -> Path:
    """Write the plant's model (``scene.xml``) and a copy of the gains beside it; return the MJCF path.

    Each link's mass and inertia tensor are scaled together (same shape, heavier), each joint's
    armature, and every joint's frictionloss and damping. The payload is not in the file: it
    is the scenario's ``[payload]``.
    """
    base = Path(base) if base is not None else NOMINAL_MODEL
    spec = mujoco.MjSpec.from_file(str(base))
    for j in JOINTS:
        joint = spec.joint(j)
        body = joint.parent
        m = params[f"mass_{j}"]
        body.mass = body.mass * m
        body.inertia = np.asarray(body.inertia) * m
        joint.armature = joint.armature * params[f"armature_{j}"]
        joint.frictionloss = joint.frictionloss * params["coulomb"]
        joint.damping = np.asarray(joint.damping) * params["viscous"]
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / "scene.xml"
    write_text(out, spec.to_xml())
    shutil.copyfile(base.parent / "gains.toml", folder / "gains.toml")
    return out


def _payload_doc(mass: float) -> dict[str, Any] | None:
    if mass <= 0:
        return None
    _, offset, radius = RATED_PAYLOAD
    return {"mass": mass, "offset": list(offset), "radius": radius}


def plant_documents(params: Mapping[str, float], model: Path) -> dict[str, dict[str, Any]]:
    """The plant's scenario documents (the shipped scenario files, overridden), by scenario name."""
    docs = {}
    for name in SCENARIO_NAMES:
        doc = tomllib.loads((scenarios_dir() / f"{name}.toml").read_text(encoding="utf-8"))
        doc["model"] = model.as_posix()
        doc["controllers"] = [c for c in doc.get("controllers", []) if c.get("type") != "MJ-PID"]
        sensing: dict[str, Any] = {"encoder_counts": int(params["encoder_counts"]),
                                   "noise": params["noise"], "delay": int(params["delay"])}  # fmt: skip
        if params["encoder_counts"] == 0 and params["noise"] == 0 and "sensing" in doc:
            sensing = {**doc["sensing"], "delay": int(params["delay"])}  # keep the scenario's own encoder
        doc["sensing"] = sensing
        payload = _payload_doc(params["payload_mass"])
        if payload is not None:
            doc["payload"] = payload
        # The figure scripts the report reads are not needed per plant.
        docs[name] = doc
    return docs


def build_plant(params: Mapping[str, float], folder: Path) -> dict[str, Scenario]:
    """Write the model variant under ``folder/model`` and parse the plant's scenarios."""
    model = write_model_variant(params, Path(folder) / "model")
    return {name: scenario_from_dict(doc, folder=scenarios_dir(), name=name)
            for name, doc in plant_documents(params, model).items()}  # fmt: skip


# ----------------------------------------------------------------------------------------------
# One plant


def plant_claims(results: Path, runs_of: Mapping[str, dict[str, RunResult]]) -> list[ClaimResult]:
    """The report's claims on this plant's runs: claims 1-7 on ``runs_of`` (by scenario, then label, as
    :func:`psmc_sim.analysis.claims.load_scenario_runs` gives them), claim 8 on the record runs under
    ``results`` (nominal variant only)."""

    def runs(name: str) -> dict[str, RunResult]:
        return dict(runs_of.get(name, {}))

    found = [
        C.claim_resume_overdamped(runs("fig8_setpoint_H")),
        C.claim_steps_compare(runs("fig9_setpoint_compare"), variants=runs(C._VARIANTS), sweeps={}),
        C.claim_powercut_resume(runs("fig10_tracking_powercut")),
        C.claim_tracking_accuracy(runs("fig11_tracking_compare")),
        C.claim_integral_action(runs("fig12_pid_vs_pd_psmc")),
        C.claim_contact(runs("contact_block_release"), runs("push_pulse")),
        C.claim_sensing(runs("sensing_noise")),
        claim_record(results, require=("nominal",)),
    ]
    return [dataclasses.replace(c, number=n) for n, c in enumerate(found, start=1)]


def _part_columns(claim: ClaimResult, part: SubClaim) -> dict[str, str]:
    pre = f"c{claim.number}.{part.key}"
    q = part.measured[0] if part.measured else None
    return {
        f"{pre}.verdict": part.verdict.value,
        f"{pre}.metric": q.key if q is not None else "",
        f"{pre}.value": _num(q.value) if q is not None else "",
        f"{pre}.worse": _worse(part),
    }


def _worse(part: SubClaim) -> str:
    """Which way the metric goes wrong: ``"high"`` (an upper threshold), ``"low"`` (a lower one), or ``""``."""
    for t in part.thresholds:
        if t.relation in ("<", "<=", "max", "within"):
            return "high"
        if t.relation in (">", ">=", "min"):
            return "low"
    return ""


def _worse_side(values: np.ndarray, verdicts: list[bool | None]) -> str:
    """Which way the metric goes wrong, read off the plants themselves: ``"low"`` if the plants on
    which the sub-claim fails have the lower median, ``"high"`` if the higher, ``""`` when either
    kind is missing (then the sub-claim's first threshold decides, :func:`_worse`)."""
    held = [v for v, ok in zip(values, verdicts, strict=True) if ok is True and np.isfinite(v)]
    failed = [v for v, ok in zip(values, verdicts, strict=True) if ok is False and np.isfinite(v)]
    if not held or not failed or np.median(failed) == np.median(held):
        return ""
    return "low" if np.median(failed) < np.median(held) else "high"


def _num(x: float) -> str:
    return repr(float(x)) if math.isfinite(float(x)) else str(float(x))


def simulate_and_judge(
    scenarios: Mapping[str, Scenario],
    results: Path,
    *,
    judge: bool = True,
    write_all: bool = False,
    keep_record: bool = False,
    nthread: int = 0,
    echo: Callable[[str], None] | None = None,
) -> tuple[dict[str, dict[str, RunResult]], list[ClaimResult] | None]:
    """Simulate ``scenarios`` and the record's trip-on nominal runs, and judge the claims on them
    (without ``judge``: only ``scenarios``, no claims).

    What a plant of the study (or a solver variant, :mod:`psmc_sim.workflows.solver_study`) is
    judged by: claims 1-7 on the runs in memory (the series of one plant: ~0.1 GB), claim 8 on the
    record runs, which are written under ``results`` (every run with ``write_all``, under
    ``results/<name>``); the sweeps are not run (:func:`plant_claims`).

    Returns:
        ``(runs, claims)``: runs by scenario name and label, the record's as ``record/<name>`` if
        ``keep_record``; the claims, or None if ``scenarios`` lacks one a claim reads.
    """
    record = load_record(DEFAULT_RECORD, scenarios, only_known=True) if judge else None
    rec_runs = (
        [] if record is None else [r for r in record_runs(record, scenarios)[0] if r.trip and r.variant == "nominal"]
    )
    items: list[tuple[str, Scenario, Path, bool]] = [(n, sc, results / n, False) for n, sc in scenarios.items()]
    items += [(f"record/{r.scenario.name}", r.scenario, r.folder(results), True) for r in rec_runs]
    scs = [sc for _, sc, _, _ in items]
    runs: dict[str, dict[str, RunResult]] = {}
    for chunk in plan_chunks(scs, _CHUNK_RUNS):
        done = simulate_scenarios([scs[i] for i in chunk], nthread=nthread)
        for i, res in zip(chunk, done, strict=True):
            name, sc, where, is_record = items[i]
            if is_record or write_all:
                write_scenario_results(sc, res, where, formats=())
            if keep_record or not is_record:
                runs[name] = {r.label: r for r in res}
            if echo is not None:
                echo(f"  {name}: {len(res)} runs")
    if record is None or any(name not in scenarios for name in SCENARIO_NAMES):
        return runs, None
    copy_record(record, results)
    return runs, plant_claims(results, {n: r for n, r in runs.items() if not n.startswith("record/")})


def evaluate_plant(plant: Plant, work: Path, *, save_series: bool = False, nthread: int = 0) -> dict[str, str]:
    """Simulate and evaluate one plant; return its ``plants.csv`` row (strings).

    Args:
        plant: The plant.
        work: A folder for the plant's model and run files (``work/plant_<i>``); removed at the
            end unless ``save_series``.
        save_series: Keep the run files.
        nthread: MuJoCo threads per batch (0: all cores).
    """
    t0 = time.perf_counter()
    folder = Path(work) / f"plant_{plant.index:05d}"
    shutil.rmtree(folder, ignore_errors=True)
    try:
        scenarios = build_plant(plant.params, folder)
        claims = simulate_and_judge(scenarios, folder / "results", write_all=save_series, nthread=nthread)[1]
        assert claims is not None  # a plant has every claim's scenario
    finally:
        if not save_series:
            shutil.rmtree(folder, ignore_errors=True)
    row = {"plant": str(plant.index)}
    row |= {k: _num(v) for k, v in plant.params.items()}
    for claim in claims:
        row[f"c{claim.number}.verdict"] = Verdict.combine(p.verdict for p in claim.parts).value
        for part in claim.parts:
            row |= _part_columns(claim, part)
    row["wall_s"] = f"{time.perf_counter() - t0:.2f}"
    return row


def _evaluate_remote(index: int, seed: int, dists_path: str, work: str, save_series: bool) -> dict[str, str]:
    """:func:`evaluate_plant` by index (what a Dask worker or a local process runs)."""
    plant = draw_plant(load_distributions(dists_path), seed, index)
    return evaluate_plant(plant, Path(work), save_series=save_series, nthread=1)


# ----------------------------------------------------------------------------------------------
# The study


@dataclass
class RobustnessOutcome:
    """What :func:`run_robustness` did."""

    done: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    interrupted: str = ""
    files: list[Path] = field(default_factory=list)


def _columns(rows: Sequence[Mapping[str, str]]) -> list[str]:
    cols: list[str] = []
    seen: set[str] = set()
    for r in rows:
        for k in r:
            if k not in seen and k != "wall_s":
                seen.add(k)
                cols.append(k)
    return cols


def _csv(rows: Sequence[Mapping[str, str]]) -> str:
    """``plants.csv``: rows by plant index, columns in first-seen order; no wall times (deterministic)."""
    import csv
    import io

    rows = sorted(rows, key=lambda r: int(r["plant"]))
    cols = _columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([r.get(c, "") for c in cols])
    return buf.getvalue()


def _read_csv(path: Path) -> dict[int, dict[str, str]]:
    import csv

    if not path.is_file():
        return {}
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    out = {}
    for r in rows:
        # A row is complete when every claim verdict is filled (a row is only ever written whole).
        if r.get("plant", "").isdigit() and all(r[k] for k in r if k.endswith(".verdict") and k.count(".") == 1):
            out[int(r["plant"])] = dict(r)
    return out


def run_robustness(
    n_plants: int,
    out: Path,
    *,
    seed: int = 0,
    distributions: Path | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    save_series: bool = False,
    echo: Callable[[str], None] = print,
) -> RobustnessOutcome:
    """Run the study: draw, simulate, evaluate every plant; write ``plants.csv`` and ``ROBUSTNESS.md``.

    Args:
        n_plants: Plants to draw (>= 1).
        out: Output folder.
        seed: Study seed; plant ``i`` is drawn from ``default_rng([seed, i])``.
        distributions: The distributions file (default :data:`DEFAULT_DISTRIBUTIONS`).
        jobs: Plants simulated at once in local worker processes (1: in this process).
        scheduler: A Dask scheduler address: plants go to its workers.
        resume: Keep the complete rows of an existing ``plants.csv`` and run the other plants.
        save_series: Keep each plant's run files under ``out/series/``.
        echo: Where the progress lines go.

    Raises:
        InputError: ``n_plants`` < 1, or a bad distributions file (before anything is written).
        KeyboardInterrupt: after the rows finished so far are written.
    """
    if isinstance(n_plants, bool) or int(n_plants) != n_plants or n_plants < 1:
        raise InputError(f"--plants: expected a whole number >= 1, got {n_plants}")
    dist_path = Path(distributions) if distributions is not None else DEFAULT_DISTRIBUTIONS
    dists = load_distributions(dist_path)
    out = Path(out)
    rows = _read_csv(out / _CSV) if resume else {}
    rows = {i: r for i, r in rows.items() if i < n_plants and _same_plant(r, draw_plant(dists, seed, i))}
    outcome = RobustnessOutcome(skipped=sorted(rows))
    todo = [i for i in range(n_plants) if i not in rows]
    out.mkdir(parents=True, exist_ok=True)
    work = out / "series" if save_series else Path(tempfile.mkdtemp(prefix="psmc-robustness-"))
    peak0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    walls: list[float] = []

    def take(row: dict[str, str]) -> None:
        i = int(row["plant"])
        walls.append(float(row.pop("wall_s", "nan")))
        rows[i] = row
        outcome.done.append(i)
        with deferred_interrupts():
            write_text(out / _CSV, _csv(list(rows.values())))
        echo(f"robustness: plant {i} done ({len(rows)}/{n_plants}, {walls[-1]:.1f} s)")

    try:
        if scheduler:
            _run_dask(scheduler, todo, seed, dist_path, work, save_series, take)
        elif jobs > 1:
            from concurrent.futures import ProcessPoolExecutor, as_completed

            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futs = [pool.submit(_evaluate_remote, i, seed, str(dist_path), str(work), save_series) for i in todo]
                for f in as_completed(futs):
                    take(f.result())
        else:
            for i in todo:
                take(evaluate_plant(draw_plant(dists, seed, i), work, save_series=save_series))
    except KeyboardInterrupt as exc:
        outcome.interrupted = str(exc) or "SIGINT"
        raise
    finally:
        if not save_series:
            shutil.rmtree(work, ignore_errors=True)
    peak_mb = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, peak0) / 1024.0
    cost = {"plants_run": len(walls), "wall_s_per_plant": float(np.median(walls)) if walls else float("nan"),
            "peak_rss_mb": peak_mb}  # fmt: skip
    cost_file = Path(out) / COST_FILE
    if walls:  # what this invocation measured is kept for a later --resume that runs nothing
        write_json(cost_file, cost)
    else:
        try:
            cost = json.loads(cost_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            pass
    with deferred_interrupts():
        outcome.files = write_study(out, [rows[i] for i in sorted(rows)], dists, dist_path, seed, cost)
    return outcome


def _same_plant(row: Mapping[str, str], plant: Plant) -> bool:
    """A resumed row belongs to the same draw (same seed and distributions)."""
    try:
        return all(float(row[k]) == v for k, v in plant.params.items())
    except (KeyError, ValueError):
        return False


def _run_dask(scheduler: str, todo: Sequence[int], seed: int, dist_path: Path, work: Path, save_series: bool,
              take: Callable[[dict[str, str]], None]) -> None:  # fmt: skip
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError(
            "--scheduler needs Dask's distributed scheduler, which is not installed (pip install 'dask[distributed]')"
        ) from None
    try:
        client = Client(scheduler, timeout=10, set_as_default=False)
    except (OSError, ValueError, TimeoutError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({first})") from None
    with client:
        futs = [client.submit(_evaluate_remote, i, seed, str(dist_path), str(work), save_series, pure=False)
                for i in todo]  # fmt: skip
        for fut in as_completed(futs, loop=client.loop):
            take(fut.result())


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion ``k / n`` (``(nan, nan)`` for ``n = 0``)."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    # At k = 0 (k = n) the bound is exactly 0 (1); rounding would leave 1e-18 there.
    return (0.0 if k == 0 else max(0.0, centre - half), 1.0 if k == n else min(1.0, centre + half))


def peak_rss_mb() -> float:
    """This process's peak resident memory [MB] (Linux ``ru_maxrss`` is in kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# ----------------------------------------------------------------------------------------------
# The study's report: ROBUSTNESS.md, figures, the worst plant


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else "nan"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def to_toml(doc: Mapping[str, Any], prefix: str = "") -> str:
    """A scenario document as TOML text (scalars, arrays, tables, arrays of tables)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not _is_table(v)]
    for k, v in doc.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            lines += ["", f"[{name}]", to_toml(v, name + ".").rstrip("\n")]
        elif _is_table(v):
            for item in v:
                lines += ["", f"[[{name}]]", to_toml(item, name + ".").rstrip("\n")]
    return "\n".join(x for x in lines) + "\n"


def _is_table(v: Any) -> bool:
    return isinstance(v, dict) or (isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v))


def write_plant(params: Mapping[str, float], folder: Path) -> list[Path]:
    """Write a plant so that ``psmc-sim run`` reproduces it: ``model/`` and ``scenarios/<name>.toml``."""
    folder = Path(folder)
    model = write_model_variant(params, folder / "model")
    files = [model]
    for name, doc in plant_documents(params, model).items():
        doc["model"] = "../model/scene.xml"
        path = folder / "scenarios" / f"{name}.toml"
        path.parent.mkdir(parents=True, exist_ok=True)
        head = f"# Plant of `psmc-sim robustness` ({name}); parameters: " + ", ".join(
            f"{k} = {v:.6g}" for k, v in params.items()
        )
        write_text(path, head + "\n" + to_toml(doc))
        files.append(path)
    return files


def _holds(v: str) -> bool | None:
    if v in (Verdict.HOLDS.value, Verdict.BY_CONSTRUCTION.value):
        return True
    if v == Verdict.FAILS.value:
        return False
    return None


def _parts(rows: Sequence[Mapping[str, str]]) -> list[tuple[int, str]]:
    """(claim number, sub-claim key) in column order."""
    out = []
    for col in _columns(rows):
        bits = col.split(".")
        if col.startswith("c") and col.endswith(".verdict") and len(bits) >= 3:
            out.append((int(bits[0][1:]), ".".join(bits[1:-1])))
    return out


def _values(rows: Sequence[Mapping[str, str]], col: str) -> np.ndarray:
    return np.array([float(r[col]) if r.get(col, "") not in ("",) else np.nan for r in rows])


def _ranks(a: np.ndarray) -> np.ndarray:
    """Ranks 0..n-1 of ``a``, ties given their average rank (as Spearman's rho needs)."""
    order = np.argsort(a, kind="mergesort")
    ranks = np.empty(a.size)
    ranks[order] = np.arange(a.size, dtype=float)
    _, inverse, counts = np.unique(a, return_inverse=True, return_counts=True)
    return np.bincount(inverse, weights=ranks)[inverse] / counts[inverse]


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation of the finite pairs (NaN with fewer than 3 or a constant side)."""
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
        return math.nan
    return float(np.corrcoef(_ranks(x[ok]), _ranks(y[ok]))[0, 1])


def _fmt(x: float) -> str:
    return "–" if not math.isfinite(x) else f"{x:.4g}"


def write_study(
    out: Path,
    rows: Sequence[dict[str, str]],
    dists: Sequence[Distribution],
    dist_path: Path,
    seed: int,
    cost: Mapping[str, float],
) -> list[Path]:
    """Write ``ROBUSTNESS.md``, the figures and the worst plant from the rows of ``plants.csv``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    files: list[Path] = []
    n = len(rows)
    names = [d.name for d in dists]
    params = {k: _values(rows, k) for k in names}
    parts = _parts(rows)
    claim_nums = sorted({c for c, _ in parts})
    fails = np.array([sum(_holds(r.get(f"c{c}.{k}.verdict", "")) is False for c, k in parts) for r in rows])
    lines = [
        "# Robustness of the claims over perturbed plants",
        "",
        f"{n} plants drawn with seed {seed} from `{dist_path.name}` (`psmc-sim robustness --plants {n} "
        f"--seed {seed}`); every claim's scenarios and the record's runs on each plant, gains as Table I, "
        "evaluated by the report's own claim code. Not run per plant: MJ-PID (MuJoCo's PID path has no payload, "
        "sensing or delay), the AW-PID sweeps of claim 2 (its AW-PID sub-claims are judged on the three variants "
        "of `fig9_awpid_variants` only, so they are not comparable with REPORT.md's, which read the sweeps), "
        "the record's payload and trip-off variants (each plant carries its own drawn payload; claim 8 is "
        "checked on the nominal "
        "variant of that plant).",
        "",
        str(cost["note"])
        if cost.get("note")
        else (
            f"Cost on this machine: median {_fmt(cost.get('wall_s_per_plant', math.nan))} s per plant, peak memory "
            f"{_fmt(cost.get('peak_rss_mb', math.nan))} MB ({int(cost.get('plants_run', 0))} plants run in the "
            f"invocation that simulated them; `{COST_FILE}`)."
        ),
        "",
        "## Parameters",
        "",
        "| parameter | law | low | high | unit | source |",
        "|---|---|---|---|---|---|",
    ]
    lines += [f"| {d.name} | {d.law} | {d.low:g} | {d.high:g} | {d.unit} | {d.source} |" for d in dists]
    lines += ["", "## Verdicts", "",
              "Hold fraction: plants on which it holds / plants on which it was tested, with the 95 % Wilson "
              "interval. Metric: the sub-claim's first measured quantity (as in REPORT.md); worst: its value on "
              "the plant farthest on the failing side of the sub-claim's threshold.", "",
              "| claim / sub-claim | holds | 95 % interval | metric | median | worst | worst plant | strongest "
              "dependence (Spearman ρ) |",
              "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    sens = np.full((len(parts), len(names)), np.nan)
    worst_of_claim: dict[int, int] = {}
    for c in claim_nums:
        verdicts = [_holds(r.get(f"c{c}.verdict", "")) for r in rows]
        k, m = sum(v is True for v in verdicts), sum(v is not None for v in verdicts)
        lo, hi = wilson(k, m)
        in_claim = [i for i, (cc, _) in enumerate(parts) if cc == c]
        cf = np.array([sum(_holds(r.get(f"c{c}.{parts[i][1]}.verdict", "")) is False for i in in_claim) for r in rows])
        worst_of_claim[c] = int(rows[int(np.argmax(cf))]["plant"]) if n else -1
        lines.append(f"| **claim {c}** | {k}/{m} | {_fmt(lo)} – {_fmt(hi)} | | | | plant {worst_of_claim[c]} | |")
        for i in in_claim:
            key = parts[i][1]
            pre = f"c{c}.{key}"
            verdicts = [_holds(r.get(f"{pre}.verdict", "")) for r in rows]
            k, m = sum(v is True for v in verdicts), sum(v is not None for v in verdicts)
            lo, hi = wilson(k, m)
            vals = _values(rows, f"{pre}.value")
            metric = next((r.get(f"{pre}.metric", "") for r in rows if r.get(f"{pre}.metric")), "")
            worse = _worse_side(vals, verdicts) or next(
                (r.get(f"{pre}.worse", "") for r in rows if r.get(f"{pre}.worse")), ""
            )
            med, worst, wp = math.nan, math.nan, "–"
            if np.isfinite(vals).any():
                med = float(np.nanmedian(vals))
                j = int(np.nanargmin(vals) if worse == "low" else np.nanargmax(vals))
                worst, wp = float(vals[j]), rows[j]["plant"]
            for p, name in enumerate(names):
                sens[i, p] = _spearman(params[name], vals)
            dep = "–"
            if np.isfinite(sens[i]).any():
                p = int(np.nanargmax(np.abs(sens[i])))
                dep = f"{names[p]} ({sens[i, p]:+.2f})"
            lines.append(f"| {key} | {k}/{m} | {_fmt(lo)} – {_fmt(hi)} | {metric} | {_fmt(med)} | {_fmt(worst)} | "
                         f"{wp} | {dep} |")  # fmt: skip
    lines += ["", "## Worst plants", "",
              "Per claim, the plant failing most of its sub-claims (first by index on ties):", "",
              "| claim | plant | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]  # fmt: skip
    by_index = {int(r["plant"]): r for r in rows}
    for c, p in worst_of_claim.items():
        if p in by_index:
            lines.append(f"| {c} | {p} | " + " | ".join(_fmt(float(by_index[p][k])) for k in names) + " |")
    if n:
        w = int(rows[int(np.argmax(fails))]["plant"])
        wparams = {k: float(by_index[w][k]) for k in PARAMETERS}
        shutil.rmtree(out / "worst_plant", ignore_errors=True)
        files += write_plant(wparams, out / "worst_plant")
        lines += ["", f"The plant failing most sub-claims overall is plant {w} ({int(fails.max())} sub-claims fail). "
                  "It is written out as `worst_plant/model/` (the model variant, with the gains) and "
                  "`worst_plant/scenarios/*.toml`; reproduce a scenario with "
                  "`psmc-sim run worst_plant/scenarios/<name>.toml`."]  # fmt: skip
    # Figures: per claim, the CDF of each sub-claim's metric; the sensitivity chart.
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    for c in claim_nums:
        in_claim = [i for i, (cc, _) in enumerate(parts) if cc == c]
        cols = min(3, len(in_claim))
        nr = math.ceil(len(in_claim) / cols)
        fig, axes = plt.subplots(nr, cols, figsize=(4.2 * cols, 2.8 * nr), squeeze=False)
        for ax, i in zip(axes.flat, in_claim, strict=False):
            key = parts[i][1]
            vals = np.sort(_values(rows, f"c{c}.{key}.value"))
            vals = vals[np.isfinite(vals)]
            metric = next((r.get(f"c{c}.{key}.metric", "") for r in rows if r.get(f"c{c}.{key}.metric")), "")
            if vals.size:
                ax.step(vals, np.arange(1, vals.size + 1) / vals.size, where="post")
            ax.set_title(key, fontsize=8)
            ax.set_xlabel(metric, fontsize=7)
            ax.set_ylabel("fraction of plants", fontsize=7)
            ax.tick_params(labelsize=7)
        for ax in list(axes.flat)[len(in_claim) :]:
            ax.set_visible(False)
        fig.suptitle(f"claim {c}: CDF of each sub-claim's metric over {n} plants", fontsize=9)
        fig.tight_layout()
        path = figs / f"claim{c}_cdf.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        files.append(path)
    fig, ax = plt.subplots(figsize=(1.0 + 0.42 * len(names), 1.2 + 0.22 * len(parts)))
    im = ax.imshow(np.nan_to_num(sens), cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    ax.set_xticks(range(len(names)), names, rotation=90, fontsize=7)
    ax.set_yticks(range(len(parts)), [f"c{c}.{k}" for c, k in parts], fontsize=6)
    fig.colorbar(im, ax=ax, label="Spearman ρ (metric vs parameter)")
    ax.set_title("Sensitivity of each sub-claim's metric", fontsize=9)
    fig.tight_layout()
    path = figs / "sensitivity.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    files.append(path)
    lines += ["", "## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in sorted(figs.glob("*.png"))]
    md = out / "ROBUSTNESS.md"
    write_text(md, "\n".join(lines) + "\n")
    files.append(md)
    return files
