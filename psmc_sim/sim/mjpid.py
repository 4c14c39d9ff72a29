"""MuJoCo's own PID actuator as a baseline: the ``mujoco.pid`` plugin (or ``<pid>``) on every joint.

This is the PID a MuJoCo user reaches for first: each ``<motor>`` of the arm is replaced by a
``mujoco.pid`` plugin actuator on the same joint (or, with ``actuator="element"``, by MuJoCo
4.0.1's built-in ``<pid>`` actuator), and the loop only writes the desired angle into
``ctrl``. Everything else (the error, its integral, the clamp) happens inside MuJoCo at the
model timestep, with ``kp = K``, ``ki = L``, ``kd = B`` joint-side (gear 1: ``ctrl`` is the
desired joint angle [rad], ``actuator_force`` the joint torque [N·m]), the output clipped at
``forcerange = ±F`` and the I term at ``±imax`` (default ``F``). It is not a reimplementation
of a paper controller and it is not stepped by :mod:`psmc_sim.sim.loop`: the loop dispatches
``MJ-PID`` runs here through the type's registry entry (engine ``"mujoco-pid"``).

Speed: the setpoints are known before a run starts, so nothing has to come back to Python
between samples. :func:`simulate_mjpid_many` steps many runs together with ``mujoco.batch``
(``Batch.rollout``: C, a thread pool, no GIL), split only where a run's inputs change (power
cuts, disturbances), at MuJoCo's own speed. :func:`simulate_mjpid_reference` is the Python loop
it replaced, one ``mj_step`` at a time, kept as the reference: the two give the same series
(``tests/sim/test_mjpid.py``; bit for bit on this machine).

The servo: these runs do not pass through the loop's torque-speed envelope (the arm's
``[servo]``), so MJ-PID's motors are ideal torque sources clipped at ``±F`` at every speed; the
run metadata says so (``meta["servo"]``). The overspeed e-stop and a ``[payload]`` are refused.

A run starts at rest at the initial pose with the integral preloaded with gravity
(``act = gravity / ki``). Power cuts set the cut actuators' ``forcerange`` to ``[0, 0]``
(``opt.disableactuator`` does not stop plugin actuators in MuJoCo 4.0.1). All joints, the
compared ones and the others, are driven by this PID: the compared joints with the run's
gains, the others with the arm's defaults (``gains.toml``); in :mod:`psmc_sim.sim.loop` the
other joints are held by PSMC (``hold_H``).

How the plugin and the element compute their force, how they differ from TL-PID and from each
other, and the MuJoCo 4.0.1 behaviour this relies on (each point checked by experiment, and by
``tests/sim/test_mjpid.py``): ``models/motoman_upj/MUJOCO_PID.md``.
"""

from __future__ import annotations

import copy
import itertools
import math
import threading
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from psmc_sim.arm.model import GAIN_NAMES, Arm
from psmc_sim.errors import InputError, PsmcSimError
from psmc_sim.results.run import RunResult
from psmc_sim.scenario.spec import ControllerSpec, Scenario
from psmc_sim.scenario.trajectory import desired
from psmc_sim.sim.outcome import (
    DIVERGENCE_SPEED_FACTOR,
    RESET_REASON,
    STOP_MARGIN,
    TIME0,
    diverged,
    run_meta,
    speed_reason,
    stop_events,
)

__all__ = [
    "ACTUATORS",
    "PLUGIN",
    "STRETCH",
    "MjPidError",
    "StoppedError",
    "instance_name",
    "pid_model",
    "simulate_mjpid",
    "simulate_mjpid_many",
    "simulate_mjpid_reference",
]

#: The MuJoCo actuator plugin used.
PLUGIN = "mujoco.pid"

#: How the PID is built: the ``mujoco.pid`` plugin, or MuJoCo's ``<pid>`` actuator element.
ACTUATORS = ("plugin", "element")


#: Longest stretch [samples] of one batched rollout: the runs check for a stop request between
#: stretches (the batch carries the state across, so where they split does not change a bit).
STRETCH = 1000


class MjPidError(InputError):
    """Gains, options or a scenario that MuJoCo's PID actuator cannot be built or run with."""


class StoppedError(PsmcSimError):
    """MJ-PID runs ended early because their caller asked them to stop (an interrupt)."""


def instance_name(joint: str) -> str:
    """Name of the plugin instance driving ``joint`` (the actuator keeps the joint's name)."""
    return f"pid_{joint}"


def _per_joint(arm: Arm, name: str, value: Any) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (arm.n_joints,)).copy()
    if np.isnan(arr).any():
        raise MjPidError(f"{name} must be numbers, got {arr.tolist()}")
    return arr


def _check_gains(arm: Arm, gains: Mapping[str, Any], imax: Any) -> tuple[dict[str, np.ndarray], np.ndarray]:
    missing = [g for g in GAIN_NAMES if g not in gains]
    if missing:
        raise MjPidError(f"gains need {', '.join(GAIN_NAMES)} per joint; missing {', '.join(missing)}")
    out = {g: _per_joint(arm, g, gains[g]) for g in GAIN_NAMES}
    for g in GAIN_NAMES:
        lo_ok = out[g] > 0 if g == "F" else out[g] >= 0
        bad = np.flatnonzero(~(lo_ok & np.isfinite(out[g])))
        if bad.size:
            j = int(bad[0])
            rel = "> 0" if g == "F" else ">= 0"
            raise MjPidError(f"{g} on joint {arm.joint_names[j]} must be finite and {rel}, got {out[g][j]!r}")
    over = np.flatnonzero(out["F"] > arm.torque_limit * (1 + 1e-12))
    if over.size:
        j = int(over[0])
        raise MjPidError(
            f"F = {out['F'][j]:g} N·m on joint {arm.joint_names[j]} exceeds the actuator's limit "
            f"{arm.torque_limit[j]:g} N·m"
        )
    lim = out["F"].copy() if imax is None else _per_joint(arm, "imax", imax)
    if (lim < 0).any():
        raise MjPidError(f"imax must be >= 0 (inf: no clamp), got {lim.tolist()}")
    return out, lim


def pid_model(arm: Arm, gains: Mapping[str, Any], *, imax: Any = None, actuator: str = "plugin") -> mujoco.MjModel:
    """The arm's scene with every motor replaced by a ``mujoco.pid`` actuator on the same joint.

    Args:
        arm: The arm; its MJCF (``arm.path``) is loaded again as an ``MjSpec``.
        gains: Per-joint (``(n_joints,)`` or scalar) joint-side gains: ``K`` [N·m/rad] -> ``kp``,
            ``B`` [N·m·s/rad] -> ``kd``, ``L`` [N·m/(rad·s)] -> ``ki``, ``F`` [N·m] -> the
            actuator's ``forcerange`` ``[-F, F]``.
        imax: Clamp of the I term [N·m] per joint (the plugin's ``imax``); None: ``F``;
            ``inf``: no clamp (the key is left out). Ignored where ``L = 0``.
        actuator: ``"plugin"``: ``mujoco.pid`` plugin actuators; ``"element"``: MuJoCo's
            ``<pid>`` actuator (``set_to_pid``, input ``"pos"``, ``imax / L`` as its state
            bound; see the module docstring).

    Returns:
        The compiled model: actuator ``a`` is named like its joint, has gear 1 (``ctrl`` = desired
        angle [rad], one control per actuator, ``actuator_force`` = joint torque [N·m]),
        ``ctrllimited`` false, group 0; with the plugin it is driven by plugin instance
        ``pid_<joint>`` (instance ``a``). ``act`` holds one integral [rad·s] per actuator with
        ``L > 0`` (and, for the element, ``imax > 0``).

    Raises:
        MjPidError: a gain is missing, negative or not finite, ``F`` exceeds the motor's limit,
            or ``actuator`` is unknown.
    """
    if actuator not in ACTUATORS:
        raise MjPidError(f"actuator must be one of {', '.join(map(repr, ACTUATORS))}, got {actuator!r}")
    g, lim = _check_gains(arm, gains, imax)
    spec = mujoco.MjSpec.from_file(str(arm.path))
    targets = [a.target for a in spec.actuators]
    if tuple(targets) != arm.joint_names:
        raise MjPidError(f"{arm.path}: actuators drive {targets}, expected {list(arm.joint_names)}")
    for act in list(spec.actuators):
        spec.delete(act)
    if actuator == "element":
        return _element_model(arm, spec, g, lim)
    spec.activate_plugin(PLUGIN)  # what <extension><plugin plugin="mujoco.pid"> does in MJCF
    for j, joint in enumerate(arm.joint_names):
        has_i = g["L"][j] > 0
        config = {"kp": repr(float(g["K"][j])), "kd": repr(float(g["B"][j]))}
        if has_i:
            config["ki"] = repr(float(g["L"][j]))
            if math.isfinite(lim[j]):
                config["imax"] = repr(float(lim[j]))
        inst = spec.add_plugin(name=instance_name(joint), plugin_name=PLUGIN)
        inst.config = config
        act = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.plugin.plugin_name = PLUGIN
        act.plugin.name = instance_name(joint)
        act.plugin.active = True
        act.actdim = 1 if has_i else 0  # must equal the plugin's own count (ki > 0, no slewmax)
        act.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        act.ctrllimited = False
        act.forcelimited = True
        act.forcerange = [-float(g["F"][j]), float(g["F"][j])]
    model = spec.compile()
    n = arm.n_joints
    if model.nactuator != n or model.nu != n or not np.array_equal(model.actuator_plugin, np.arange(n)):
        raise MjPidError(f"{arm.path}: expected {n} plugin actuators, got {model.actuator_plugin}")
    return model


def _element_model(arm: Arm, spec: mujoco.MjSpec, g: dict[str, np.ndarray], lim: np.ndarray) -> mujoco.MjModel:
    """``spec`` (motors deleted) with a ``<pid>`` actuator on every joint: see ``pid_model``."""
    for j, joint in enumerate(arm.joint_names):
        # The element's imax bounds the integral state [rad s] (0: unclamped); an I-term bound of
        # 0 N·m is no integral at all.
        ki = float(g["L"][j]) if lim[j] > 0 else 0.0
        state_max = float(lim[j]) / ki if ki > 0 and math.isfinite(lim[j]) else 0.0
        act = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_pid(
            kp=float(g["K"][j]),
            kv=float(g["B"][j]),
            ki=ki,
            imax=state_max,
            ctrlspec=int(mujoco.mjtCtrlInput.mjINPUT_POS),  # one control: the position setpoint
        )
        act.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        act.ctrllimited = False
        act.forcelimited = True
        act.forcerange = [-float(g["F"][j]), float(g["F"][j])]
    model = spec.compile()
    n = arm.n_joints
    pid = int(mujoco.mjtDyn.mjDYN_PID)
    has_i = (g["L"] > 0) & (lim > 0)
    if (
        model.nactuator != n
        or model.nu != n
        or not (model.actuator_gaintype == int(mujoco.mjtGain.mjGAIN_PID)).all()
        or not np.array_equal(model.actuator_dyntype == pid, has_i)
        or not np.array_equal(model.actuator_actnum, has_i.astype(model.actuator_actnum.dtype))
    ):
        raise MjPidError(
            f"{arm.path}: expected {n} <pid> actuators with one control each, got nactuator = "
            f"{model.nactuator}, nu = {model.nu}, actnum = {model.actuator_actnum.tolist()}"
        )
    return model


def _refuse(scenario: Scenario) -> None:
    what = []
    if scenario.sensing is not None:
        what.append("[sensing] (the plugin reads the exact joint angle and velocity)")
    if scenario.obstacles:
        what.append("[[obstacles]]")
    if scenario.safety is not None and scenario.safety.overspeed == "estop":
        what.append('[safety] overspeed = "estop"')
    if scenario.payload is not None:
        what.append("[payload] (the PID model is rebuilt from the MJCF file, without it)")
    if what:
        raise MjPidError(
            f"{scenario.name}: MJ-PID (MuJoCo's PID actuator) runs do not support {', '.join(what)}; "
            "not implemented, run this scenario with the other controller types"
        )


def _run_gains(arm: Arm, scenario: Scenario, spec: ControllerSpec) -> dict[str, np.ndarray]:
    gains = {name: arm.default_gains[name].copy() for name in GAIN_NAMES}
    idx = list(scenario.compare)
    for name in GAIN_NAMES:
        if name not in spec.params:
            raise MjPidError(f"{spec.label}: MJ-PID needs parameter {name} (got {sorted(spec.params)})")
        gains[name][idx] = np.broadcast_to(np.asarray(spec.params[name], dtype=float), (len(idx),))
    return gains


def simulate_mjpid(scenario: Scenario, spec: ControllerSpec) -> RunResult:
    """One run of ``scenario`` with MuJoCo's PID actuator on every joint.

    The compared joints use ``spec.params`` (``K``, ``B``, ``L``, ``F`` over
    ``scenario.compare``; optionally ``imax`` [N·m], default ``F``); all other joints use the
    same PID with the arm's default gains (not PSMC: see the module docstring).
    ``spec.params["actuator"]`` (default ``"plugin"``) picks the ``mujoco.pid`` plugin or the
    ``<pid>`` element (``"element"``), for every joint.

    Each control sample, in this order: write ``p_d`` into ``ctrl``; ``mj_forward`` gives the
    PID's output ``f`` at this state; joints in a power cut get ``forcerange = [0, 0]``; apply
    disturbances (``qfrc_applied`` / ``xfrc_applied``); record; check (non-finite state or a
    joint faster than ``DIVERGENCE_SPEED_FACTOR`` times its maximum speed: diverged; mechanical
    stops: events); then ``mj_step`` ``control_period / timestep`` times. ``applied`` is MuJoCo's
    ``actuator_force`` of the first of those steps.

    That is the order of :func:`simulate_mjpid_reference`; this function runs it batched
    (:func:`simulate_mjpid_many`) with the same result.

    Returns:
        A :class:`RunResult` like :func:`psmc_sim.sim.loop.simulate_many` gives (``q`` is NaN,
        ``sensordata`` empty), with ``meta`` holding the same keys plus ``actuator`` and ``imax``.

    Raises:
        MjPidError: the scenario has sensing, obstacles or the overspeed e-stop (not supported),
            a gain is missing or invalid, or ``actuator`` is unknown.
    """
    return simulate_mjpid_many([(scenario, spec)])[0]


def simulate_mjpid_reference(scenario: Scenario, spec: ControllerSpec) -> RunResult:
    """The reference implementation of :func:`simulate_mjpid`: one Python ``mj_step`` at a time.

    The loop :func:`simulate_mjpid` ran before it went through ``mujoco.batch`` (the order of
    its docstring, sample by sample: ``mj_forward`` for ``f``, then ``control_period /
    timestep`` ``mj_step`` calls). Kept so that ``tests/sim/test_mjpid.py`` can check that the
    batched path gives the same time series; it is about ten times slower.
    """
    prep = _prepare(scenario, spec)
    data = _start(scenario, prep.model, prep.gains)
    rec = _run_reference(scenario.arm, prep.model, data, prep.inputs, prep.t, scenario.control_period, prep.gains["F"])
    return _result(scenario, spec, scenario.arm, prep.t, prep.inputs, rec, prep.gains["F"], prep.meta)


def simulate_mjpid_many(
    runs: Sequence[tuple[Scenario, ControllerSpec]], *, nthread: int = 0, stop: threading.Event | None = None
) -> list[RunResult]:
    """Many MJ-PID runs, stepped together by ``mujoco.batch`` (C, on a thread pool, no GIL).

    The setpoint schedule of an MJ-PID run is known before it starts, so the runs are open
    loop from Python's side: each is split at the samples where its inputs change (a power
    cut starts or ends, a disturbance starts or ends, a run ends), and every stretch between
    two such samples is one ``Batch.rollout`` call for all runs still going, with ``ctrl``
    set to ``p_d`` at every substep. Between stretches the cut joints' ``forcerange`` is set
    to ``[0, 0]`` (each run has a model of its own) and ``qfrc_applied`` / ``xfrc_applied``
    are written; the batch carries each run's whole integration state (including the solver's
    warm start) from one stretch to the next, so the series equal
    :func:`simulate_mjpid_reference`'s step for step. ``f`` (the PID output before a cut) is
    the recorded ``actuator_force`` where no joint is cut, and one batched ``mj_forward`` of
    the uncut model at the recorded states of the samples where one is.

    Args:
        runs: (scenario, MJ-PID spec) pairs; any scenarios, gains and variants. Runs whose
            models have the same layout (variant, integral states, substeps per sample; with
            the plugin, the same gains) share one batch.
        nthread: Threads of the batch (0: one per core).
        stop: Checked between stretches (at most :data:`STRETCH` samples long): once set, the
            runs end with :class:`StoppedError` (the caller was interrupted).

    Returns:
        One :class:`RunResult` per run, in the order given (see :func:`simulate_mjpid`).

    Raises:
        MjPidError: as :func:`simulate_mjpid`, for the first run that has the problem.
        StoppedError: ``stop`` was set.
    """
    preps = []
    for sc, spec in runs:  # about 15 ms per distinct model: a stop request is heard here too
        if stop is not None and stop.is_set():
            raise StoppedError("MJ-PID runs stopped: the caller was interrupted")
        preps.append(_prepare(sc, spec, share_model=True))
    recs: list[_Rec | None] = [None] * len(preps)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, (sc, _) in enumerate(runs):
        m = preps[i].model
        nsub = round(sc.control_period / float(m.opt.timestep))
        # A plugin instance reads its config (kp, ki, kd, imax) once, from the model its MjData
        # was made from, which in a batch is the batch's model: runs share a batch only if their
        # plugin configs are equal (checked: tests/sim/test_mjpid.py). The <pid> element reads
        # its gains from each run's own model.
        config = m.plugin_attr.tobytes() if preps[i].actuator == "plugin" else b""
        key = (id(sc.arm), preps[i].actuator, config, nsub, m.na, m.npluginstate, tuple(m.actuator_actnum))
        groups.setdefault(key, []).append(i)
    for members in groups.values():
        done = _run_batch([runs[i][0] for i in members], [preps[i] for i in members], nthread, stop)
        for i, rec in zip(members, done, strict=True):
            recs[i] = rec
    out = []
    for (sc, spec), prep, one in zip(runs, preps, recs, strict=True):
        assert one is not None
        out.append(_result(sc, spec, sc.arm, prep.t, prep.inputs, one, prep.gains["F"], prep.meta))
    return out


#: The state spec the batch records the clock with (``time`` is not an array field).
_TIME = mujoco.mjtState.mjSTATE_TIME


class _Prep(NamedTuple):
    """One run made ready: its model, gains, inputs on the time grid ``t`` and metadata."""

    model: mujoco.MjModel
    gains: dict[str, np.ndarray]
    actuator: str
    t: np.ndarray
    inputs: _Inputs
    meta: dict[str, Any]


#: Compiled PID models by (arm, variant, gains, imax): a sweep or a batch compiles each once.
_MODELS: dict[tuple[Any, ...], tuple[Arm, mujoco.MjModel]] = {}
_MODELS_MAX = 32


def _model_copy(
    arm: Arm, gains: dict[str, np.ndarray], imax: np.ndarray | None, actuator: str, *, shared: bool = False
) -> mujoco.MjModel:
    """:func:`pid_model`'s model, compiled once per key: a copy, or with ``shared`` the cached model itself.

    A run with power cuts edits its model's force ranges, so it needs a copy of its own; a run
    without any (``shared``) only ever writes the uncut ranges the model already has.
    """
    key = (id(arm), actuator, *(gains[g].tobytes() for g in GAIN_NAMES), None if imax is None else imax.tobytes())
    hit = _MODELS.get(key)
    if hit is None or hit[0] is not arm:
        if len(_MODELS) >= _MODELS_MAX:
            _MODELS.pop(next(iter(_MODELS)))
        hit = _MODELS[key] = (arm, pid_model(arm, gains, imax=imax, actuator=actuator))  # holds arm: id not reused
    return hit[1] if shared else copy.copy(hit[1])


def _prepare(scenario: Scenario, spec: ControllerSpec, *, share_model: bool = False) -> _Prep:
    _refuse(scenario)
    actuator = spec.params.get("actuator", "plugin")
    if actuator not in ACTUATORS:
        raise MjPidError(
            f"{spec.label}: MJ-PID actuator must be one of {', '.join(map(repr, ACTUATORS))}, got {actuator!r}"
        )
    arm = scenario.arm
    gains = _run_gains(arm, scenario, spec)
    imax_param = spec.params.get("imax")
    imax = None
    if imax_param is not None:
        imax = gains["F"].copy()
        imax[list(scenario.compare)] = np.broadcast_to(np.asarray(imax_param, dtype=float), (len(scenario.compare),))
    model = _model_copy(arm, gains, imax, actuator, shared=share_model and not scenario.power_cuts)
    T = scenario.control_period
    N = round(scenario.duration / T) + 1
    t = np.arange(N) * T
    inputs = _inputs(scenario, model, t)
    what = PLUGIN if actuator == "plugin" else "<pid> element (mjDYN_PID)"
    meta = {
        **run_meta(scenario, arm, servo=False),  # not through the loop: no torque-speed envelope
        "sensors": [],  # the PID model carries no sensors
        "actuator": f"{what} on every joint (other joints: the arm's default gains)",
        "imax": (gains["F"].copy() if imax is None else imax).tolist(),
    }
    return _Prep(model, gains, actuator, t, inputs, meta)


class _Inputs(NamedTuple):
    """The run's desired angles and disturbances on its time grid ``(N,)``."""

    PD: np.ndarray  # (N, n) desired angles [rad]
    ON: np.ndarray  # (N, n) actuator powered (False in a power cut)
    TAU: np.ndarray  # (N, n) joint-torque disturbances [N·m]
    loads: list[tuple[int, np.ndarray, np.ndarray]]  # body id, active samples, wrench


class _Rec(NamedTuple):
    """What a run records: series ``(N, n)``, the samples recorded, why it ended early."""

    p: np.ndarray
    v: np.ndarray
    f: np.ndarray
    applied: np.ndarray
    first_stop: np.ndarray  # (n,) first sample at a mechanical stop, -1: never
    ended: int
    reason: str


def _inputs(scenario: Scenario, model: mujoco.MjModel, t: np.ndarray) -> _Inputs:
    n = scenario.arm.n_joints
    N = t.size
    PD = desired(scenario, t)
    ON = np.ones((N, n), dtype=bool)
    for cut in scenario.power_cuts:
        ks = (t >= cut.start - 1e-12) & (t < cut.end - 1e-12)
        ON[np.ix_(np.flatnonzero(ks), np.asarray(cut.joints, dtype=int))] = False
    TAU = np.zeros((N, n))
    loads: list[tuple[int, np.ndarray, np.ndarray]] = []
    for d in scenario.disturbances:
        ks = (t >= d.start - 1e-12) & (t < d.end - 1e-12)
        if d.kind == "joint_torque":
            TAU[ks, int(d.target)] += d.value[0]
        else:
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, str(d.target))
            loads.append((bid, ks, np.asarray(d.value, dtype=float)))
    return _Inputs(PD, ON, TAU, loads)


def _start(scenario: Scenario, model: mujoco.MjModel, gains: dict[str, np.ndarray]) -> mujoco.MjData:
    """At rest at the initial pose, the integral preloaded with gravity (``act = f0 / ki``), settled."""
    arm = scenario.arm
    data = mujoco.MjData(model)
    p0 = np.asarray(scenario.initial, dtype=float)
    f0 = arm.gravity_torque(p0)
    data.qpos[arm.qpos_adr] = p0
    data.ctrl[:] = p0
    for a in range(arm.n_joints):
        if model.actuator_actnum[a]:
            data.act[model.actuator_actadr[a]] = f0[a] / gains["L"][a]
    mujoco.mj_forward(model, data)
    T = scenario.control_period
    nsub = round(T / float(model.opt.timestep))
    for _ in range(round(scenario.settle / T) * nsub):  # settle pre-roll, p_d = p0, not recorded
        mujoco.mj_step(model, data)
    data.time = TIME0  # a clock origin above 0: MuJoCo's reset (clock back to 0) is always visible
    return data


def _run_reference(
    arm: Arm, model: mujoco.MjModel, data: mujoco.MjData, inputs: _Inputs, t: np.ndarray, T: float, F: np.ndarray
) -> _Rec:
    """The reference loop's samples, in the order of :func:`simulate_mjpid`'s docstring; ``F`` [N·m] the limits."""
    qadr, dadr = arm.qpos_adr, arm.dof_adr
    N, n = t.size, arm.n_joints
    nsub = round(T / float(model.opt.timestep))
    t_start = data.time
    on_range = np.column_stack([-F, F])
    p, v, f, applied = (np.empty((N, n)) for _ in range(4))
    first_stop = np.full(n, -1, dtype=np.int64)
    lo, hi = arm.joint_range[:, 0] + STOP_MARGIN, arm.joint_range[:, 1] - STOP_MARGIN
    vdiv = DIVERGENCE_SPEED_FACTOR * arm.max_speed
    ended, reason = N, ""
    for k in range(N):
        P, V = data.qpos[qadr].copy(), data.qvel[dadr].copy()
        if not (np.isfinite(P).all() and np.isfinite(V).all()):
            ended, reason = k, diverged(t[k], "non-finite joint state")
        elif (np.abs(V) > vdiv).any():
            ended, reason = k, diverged(t[k], speed_reason(arm, V))
        if reason:
            break
        data.ctrl[:] = inputs.PD[k]
        model.actuator_forcerange[:] = on_range
        mujoco.mj_forward(model, data)  # the PID's output at this state, before any cut
        f[k] = data.actuator_force
        model.actuator_forcerange[:] = on_range * inputs.ON[k][:, None]  # [0, 0]: MuJoCo clips to zero
        data.qfrc_applied[dadr] = inputs.TAU[k]
        for bid, _, _ in inputs.loads:
            data.xfrc_applied[bid] = 0.0
        for bid, ks, wrench in inputs.loads:  # loads on one body add up
            if ks[k]:
                data.xfrc_applied[bid] += wrench
        p[k], v[k] = P, V
        new = (first_stop < 0) & ((P < lo) | (P > hi))
        first_stop[new] = k
        for sub in range(nsub):
            mujoco.mj_step(model, data)
            if sub == 0:
                applied[k] = data.actuator_force
        if data.time < t_start + (k + 1) * T - 0.5 * float(model.opt.timestep):  # MuJoCo reset it
            ended, reason = k + 1, diverged(t[k] + T, RESET_REASON)
            break
    model.actuator_forcerange[:] = on_range
    return _Rec(p, v, f, applied, first_stop, ended, reason)


def _change_points(inputs: _Inputs, N: int) -> set[int]:
    """Samples ``k > 0`` where a run's power, joint disturbances or body loads differ from ``k - 1``."""
    pts: set[int] = set()
    for arr in (inputs.ON, inputs.TAU, *(ks for _, ks, _ in inputs.loads)):
        a = arr.reshape(N, -1)
        pts.update((np.flatnonzero((a[1:] != a[:-1]).any(axis=1)) + 1).tolist())
    return pts


def _run_batch(
    scenarios: list[Scenario], preps: list[_Prep], nthread: int, stop: threading.Event | None = None
) -> list[_Rec]:
    """Runs of one model layout through ``mujoco.batch``: see :func:`simulate_mjpid_many`."""
    arm = scenarios[0].arm
    qadr, dadr = arm.qpos_adr, arm.dof_adr
    models = [p.model for p in preps]
    nsim, n = len(preps), arm.n_joints
    dt = float(models[0].opt.timestep)
    nsub = round(scenarios[0].control_period / dt)
    Ns = np.array([p.t.size for p in preps])
    b = mj_batch.Batch(models[0], nsim=nsim, nthread=nthread)
    b.set_models(models)
    b.reset()
    qpos, qvel, act, ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("act"), b.bind("ctrl")
    qfrc, xfrc, clock = b.bind("qfrc_applied"), b.bind("xfrc_applied"), b.bind("time")
    ranges = [np.column_stack([-p.gains["F"], p.gains["F"]]) for p in preps]
    # Start as _start does: at rest at the initial pose, the integral preloaded with gravity.
    for i, (sc, prep) in enumerate(zip(scenarios, preps, strict=True)):
        p0 = np.asarray(sc.initial, dtype=float)
        f0 = arm.gravity_torque(p0)
        qpos[i, qadr] = p0
        ctrl[i] = p0
        m = prep.model
        for a in range(n):
            if m.actuator_actnum[a]:
                act[i, m.actuator_actadr[a]] = f0[a] / prep.gains["L"][a]
    settle = np.array([round(sc.settle / sc.control_period) * nsub for sc in scenarios])
    for nstep in np.unique(settle):  # settle pre-roll, p_d = p0, not recorded
        if nstep > 0:
            b.step(np.flatnonzero(settle == nstep), nstep=int(nstep))
    clock[:] = TIME0
    Nmax = int(Ns.max())
    any_cut = any(not p.inputs.ON.all() for p in preps)
    na = models[0].na if any_cut else 0  # act is needed only for the PID's output during a cut
    record = ("qpos", "qvel", "actuator_force", _TIME, *(("act",) if na else ()))
    Q = np.full((nsim, Nmax, models[0].nq), np.nan)
    V = np.full((nsim, Nmax, models[0].nv), np.nan)
    A = np.zeros((nsim, Nmax, max(na, 1)))
    applied = np.full((nsim, Nmax, n), np.nan)
    tend = np.full((nsim, Nmax), np.nan)  # the clock after each sample's substeps [s]
    changes = {0, *(k for prep in preps for k in _change_points(prep.inputs, prep.t.size))}
    # Stretches also end where a run ends, and every STRETCH samples (a stop request waits one
    # stretch at most); there the inputs stay as they are.
    cuts = sorted({*changes, *Ns.tolist(), *range(STRETCH, Nmax, STRETCH)})
    for k0, k1 in itertools.pairwise(cuts):
        if stop is not None and stop.is_set():
            raise StoppedError("MJ-PID runs stopped: the caller was interrupted")
        ids = np.flatnonzero(Ns > k0)
        rows = _rows(ids)
        if k0 in changes:
            for i in ids.tolist():
                inp = preps[i].inputs
                models[i].actuator_forcerange[:] = ranges[i] * inp.ON[k0][:, None]  # [0, 0]: MuJoCo clips to zero
                qfrc[i, dadr] = inp.TAU[k0]
                for bid, _, _ in inp.loads:
                    xfrc[i, bid] = 0.0
                for bid, ks, wrench in inp.loads:  # loads on one body add up
                    if ks[k0]:
                        xfrc[i, bid] += wrench
            b.set_models(models)  # the batch reads the edited force ranges from here on
        Q[rows, k0], V[rows, k0] = qpos[rows], qvel[rows]
        if na:
            A[rows, k0, :na] = act[rows]
        control = np.stack([np.repeat(preps[i].inputs.PD[k0:k1], nsub, axis=0) for i in ids])
        out = b.rollout((k1 - k0) * nsub, control, record=record, ids=ids)
        first = slice(0, None, nsub)  # each sample's first substep
        last = slice(nsub - 1, None, nsub)
        applied[rows, k0:k1] = out["actuator_force"][:, first]
        tend[rows, k0:k1] = out[_TIME][:, last, 0]
        # The state at sample k + 1 is the one after sample k's last substep.
        Q[rows, k0 + 1 : k1] = out["qpos"][:, last][:, :-1]
        V[rows, k0 + 1 : k1] = out["qvel"][:, last][:, :-1]
        if na:
            A[rows, k0 + 1 : k1, :na] = out["act"][:, last][:, :-1]
    for i in range(nsim):
        models[i].actuator_forcerange[:] = ranges[i]
    f = applied  # where nothing is cut, the PID's output is what was applied (_result copies each run's)
    if any_cut:
        f = applied.copy()
        _forward_cut_samples(preps, Q, V, A, f)
    p, v = _columns(Q, qadr), _columns(V, dadr)
    return [_finish(arm, preps[i], p[i], v[i], f[i], applied[i], tend[i]) for i in range(nsim)]


def _rows(ids: np.ndarray) -> slice | np.ndarray:
    """``ids`` (sorted, unique) as a slice where they are contiguous: numpy then copies without gathering."""
    return slice(int(ids[0]), int(ids[-1]) + 1) if ids.size and ids[-1] - ids[0] + 1 == ids.size else ids


def _columns(X: np.ndarray, adr: np.ndarray) -> np.ndarray:
    """``X[:, :, adr]``, a view where ``adr`` is all of the last axis in order (the arm's joints only)."""
    return X if np.array_equal(adr, np.arange(X.shape[2])) else X[:, :, adr]


def _forward_cut_samples(preps: list[_Prep], Q: np.ndarray, V: np.ndarray, A: np.ndarray, f: np.ndarray) -> None:
    """``f`` where a joint is cut: the uncut model's ``actuator_force`` at those states (one batched forward).

    Args:
        preps: The runs.
        Q, V, A: ``(nsim, N, nq)``, ``(nsim, N, nv)``, ``(nsim, N, na)`` each sample's
            ``qpos``, ``qvel`` and ``act``.
        f: ``(nsim, N, n)`` the recorded ``actuator_force``, overwritten at those samples.
    """
    ii, kk = [], []
    for i, prep in enumerate(preps):
        ks = np.flatnonzero(~prep.inputs.ON.all(axis=1))
        ii.extend([i] * ks.size)
        kk.extend(ks.tolist())
    if not ii:
        return
    rows, ks = np.array(ii), np.array(kk)
    na = preps[0].model.na
    fb = mj_batch.Batch(preps[0].model, nsim=rows.size)
    fb.set_models([preps[i].model for i in rows])
    fb.reset(stage=int(mujoco.mjtStage.mjSTAGE_NONE))
    fb.bind("qpos")[:] = Q[rows, ks]
    fb.bind("qvel")[:] = V[rows, ks]
    if na:
        fb.bind("act")[:] = A[rows, ks, :na]
    fb.bind("ctrl")[:] = np.array([preps[i].inputs.PD[k] for i, k in zip(rows, ks, strict=True)])
    force = fb.bind("actuator_force")  # bound before the call: a field bound after it reads zero
    fb.forward()
    f[rows, ks] = force


def _finish(
    arm: Arm, prep: _Prep, p: np.ndarray, v: np.ndarray, f: np.ndarray, applied: np.ndarray, tend: np.ndarray
) -> _Rec:
    """One run's record from the batch's series: where and why it ended, its first stop samples.

    The same checks as :func:`_run_reference`, in its order: a sample whose state is not
    finite, or has a joint faster than ``DIVERGENCE_SPEED_FACTOR`` times its maximum speed,
    ends the run there; a clock behind its schedule after a sample's substeps (MuJoCo reset the
    simulation, or the batch stopped stepping it on a warning) ends it after that sample.
    """
    N, T = prep.t.size, float(prep.t[1] - prep.t[0]) if prep.t.size > 1 else 1.0
    p, v, f, applied, tend = p[:N], v[:N], f[:N], applied[:N], tend[:N]
    vdiv = DIVERGENCE_SPEED_FACTOR * arm.max_speed
    bad = ~(np.isfinite(p).all(axis=1) & np.isfinite(v).all(axis=1)) | (np.abs(v) > vdiv).any(axis=1)
    half_dt = 0.5 * float(prep.model.opt.timestep)
    late = tend < TIME0 + (np.arange(N) + 1) * T - half_dt
    kd = int(np.argmax(bad)) if bad.any() else N
    kr = int(np.argmax(late)) if late.any() else N
    ended, reason = N, ""
    if kd < N and kd <= kr:
        ok = np.isfinite(p[kd]).all() and np.isfinite(v[kd]).all()
        ended, reason = kd, diverged(prep.t[kd], speed_reason(arm, v[kd]) if ok else "non-finite joint state")
    elif kr < N:
        ended, reason = kr + 1, diverged(prep.t[kr] + T, RESET_REASON)
    lo, hi = arm.joint_range[:, 0] + STOP_MARGIN, arm.joint_range[:, 1] - STOP_MARGIN
    out = (p[:ended] < lo) | (p[:ended] > hi)
    first_stop = np.where(out.any(axis=0), np.argmax(out, axis=0), -1).astype(np.int64)
    return _Rec(p, v, f, applied, first_stop, ended, reason)


def _result(
    scenario: Scenario,
    spec: ControllerSpec,
    arm: Arm,
    t: np.ndarray,
    inputs: _Inputs,
    rec: _Rec,
    F: np.ndarray,
    meta: dict[str, Any],
) -> RunResult:
    ended, n = rec.ended, arm.n_joints
    f_rec = rec.f[:ended]
    return RunResult(
        label=spec.label,
        controller=spec.type,
        params={k: (list(val) if isinstance(val, tuple) else val) for k, val in spec.params.items()},
        scenario=scenario.name,
        joint_names=arm.joint_names,
        compare=tuple(scenario.compare),
        t=t[:ended].copy(),
        p_d=inputs.PD[:ended].copy(),
        p=rec.p[:ended].copy(),
        v=rec.v[:ended].copy(),
        f=f_rec.copy(),
        applied=rec.applied[:ended].copy(),
        q=np.full((ended, n), np.nan),
        saturated=np.abs(f_rec) >= F * (1.0 - 1e-9),
        power_off=~inputs.ON[:ended],
        F=F.copy(),
        status="diverged" if rec.reason else "ok",
        reason=rec.reason,
        events=tuple(stop_events(arm, rec.first_stop, rec.p, t, ended)),
        meta=meta,
        sensordata=np.zeros((ended, 0)),
    )
