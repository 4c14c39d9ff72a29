"""MuJoCo's PID as a baseline (``mujoco.pid`` plugin, ``<pid>`` element): model, tracking, saturation, cuts."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from conftest import MODEL

from psmc_sim import load_scenario, simulate_many, summarize
from psmc_sim.scenario.parse import ControllerSpec
from psmc_sim.sim.mjpid import (
    ACTUATORS,
    PLUGIN,
    instance_name,
    pid_model,
    simulate_mjpid,
    simulate_mjpid_many,
    simulate_mjpid_reference,
)

HEAD = f'''
model = "{MODEL.as_posix()}"
initial = "A"
compare = ["S"]
settle = 0.2
'''
STEP_S = """
[[segments]]
kind = "step"
t = 0.1
joints = ["S"]
by = [{by}]
"""
TL_PID = """
[[controllers]]
type = "TL-PID"
K = 10000.0
B = 20.0
L = 20000.0
F = 30.0
"""


def _mj_spec(sc, label="MJ-PID", **extra) -> ControllerSpec:
    """An MJ-PID spec with the gains of the scenario's first (TL-PID) controller."""
    return ControllerSpec(type="MJ-PID", label=label, params={**sc.controllers[0].params, **extra})


def _scenario(write_scenario, body: str, duration: float = 1.0):
    return load_scenario(write_scenario(HEAD + f"duration = {duration}\n" + body + TL_PID))


def test_model_has_six_plugin_actuators_with_joint_side_gains(write_scenario):
    sc = _scenario(write_scenario, STEP_S.format(by=2.0))
    arm = sc.arm
    model = pid_model(arm, arm.default_gains)
    assert model.nu == 6 and model.nplugin == 6
    np.testing.assert_array_equal(model.actuator_plugin, np.arange(6))
    np.testing.assert_array_equal(model.actuator_gear[:, 0], np.ones(6))
    assert model.actuator_forcelimited.all() and not model.actuator_ctrllimited.any()
    np.testing.assert_allclose(model.actuator_forcerange[:, 1], arm.default_gains["F"])
    assert model.na == 6  # one integral per joint (ki > 0)
    for j, name in enumerate(arm.joint_names):
        assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, j) == name
        trn = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[j, 0])
        assert trn == name
        assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_PLUGIN, j) == instance_name(name)
        # the instance's config values, in the plugin's attribute order kp, ki, kd, imax, slewmax
        values = bytes(model.plugin_attr[model.plugin_attradr[j] :]).split(b"\0")[:5]
        expected = [arm.default_gains[g][j] for g in ("K", "L", "B", "F")]
        assert [float(x) for x in values[:4]] == expected and values[4] == b""
    # Gravity preload: act is the error integral [rad s], so act = g / ki holds the arm at rest.
    data = mujoco.MjData(model)
    p0 = np.asarray(sc.initial)
    g = arm.gravity_torque(p0)
    data.qpos[arm.qpos_adr] = p0
    data.ctrl[:] = p0
    data.act[:] = g / arm.default_gains["L"]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.actuator_force, g, atol=1e-12)
    assert PLUGIN == "mujoco.pid"


def test_model_refuses_bad_gains(write_scenario):
    arm = _scenario(write_scenario, STEP_S.format(by=2.0)).arm
    with pytest.raises(ValueError, match="exceeds the actuator's limit"):
        pid_model(arm, {**arm.default_gains, "F": arm.torque_limit * 2})
    with pytest.raises(ValueError, match="missing L"):
        pid_model(arm, {k: v for k, v in arm.default_gains.items() if k != "L"})


def test_small_step_is_tracked_within_the_limit(write_scenario):
    sc = _scenario(write_scenario, STEP_S.format(by=2.0))
    r = simulate_mjpid(sc, _mj_spec(sc))
    assert r.status == "ok" and r.t.size == 1001
    assert r.p.shape == r.f.shape == (1001, 6) and np.isnan(r.q).all()
    # starts at rest, holding gravity from the first sample
    assert np.abs(r.p[0] - np.asarray(sc.initial)).max() < 1e-9
    np.testing.assert_allclose(r.f[0], sc.arm.gravity_torque(np.asarray(sc.initial)), atol=1e-6)
    assert math.degrees(abs(r.e[-1, 0])) < 0.1
    assert (np.abs(r.f) <= r.F * (1 + 1e-12)).all()
    np.testing.assert_array_equal(r.applied, r.f)
    s = summarize(r)  # the metrics read the meta like a simulate() run's
    assert s["joints"]["S"]["overshoot_deg"] >= 0.0


def test_large_step_saturates(write_scenario):
    sc = _scenario(write_scenario, STEP_S.format(by=15.0))
    r = simulate_mjpid(sc, _mj_spec(sc))
    assert r.status == "ok"
    assert r.saturated[:, 0].sum() * 0.001 > 0.1
    assert np.abs(r.f[:, 0]).max() == pytest.approx(30.0, abs=1e-9)


def test_power_cut_zeroes_the_applied_torque_while_the_pid_runs(write_scenario):
    cut = '[[power_cuts]]\nstart = 0.3\nend = 0.5\njoints = ["S"]\n'
    sc = _scenario(write_scenario, STEP_S.format(by=5.0) + cut)
    r = simulate_mjpid(sc, _mj_spec(sc))
    off = r.power_off[:, 0]
    assert off.sum() == 200 and not r.power_off[:, 1:].any()
    assert (r.applied[off, 0] == 0.0).all()
    assert np.abs(r.f[off, 0]).max() > 1.0  # the controller, unaware, still asks for torque
    np.testing.assert_array_equal(r.applied[~off], r.f[~off])
    # the uncut joints keep their torque (gravity on L) through the cut
    assert np.abs(r.applied[off, 1]).min() > 1.0


def test_step_overshoot_against_tl_pid(write_scenario):
    """Gains K=1e4, B=20, L=2e4 on a 15 deg step of joint S: numbers for the report."""
    sc = _scenario(write_scenario, STEP_S.format(by=15.0), duration=2.0)
    tl = simulate_many([(sc, sc.controllers[0])], engine="numpy")[0]
    mj = simulate_mjpid(sc, _mj_spec(sc))
    raw = simulate_mjpid(sc, _mj_spec(sc, label="MJ-PID imax=inf", imax=(math.inf,)))
    rows = {r.label: summarize(r)["joints"]["S"] for r in (tl, mj, raw)}
    for label, m in rows.items():
        print(f"{label}: overshoot {m['overshoot_deg']:.3f} deg, saturated {m['sat_s']:.3f} s")
        assert m["overshoot_deg"] > 0.5 and m["sat_s"] > 0.1
    # Without the integral clamp the plugin is TL-PID's sampled law: same series to rounding.
    assert np.abs(raw.p[:, 0] - tl.p[:, 0]).max() < 1e-9


def test_refuses_what_it_does_not_implement(write_scenario):
    body = STEP_S.format(by=2.0) + '[safety]\noverspeed = "estop"\n'
    sc = _scenario(write_scenario, body)
    with pytest.raises(ValueError, match="not support.*estop"):
        simulate_mjpid(sc, _mj_spec(sc))
    sc = _scenario(write_scenario, STEP_S.format(by=2.0) + "[sensing]\nnoise = 0.01\n")
    with pytest.raises(ValueError, match="sensing"):
        simulate_mjpid(sc, _mj_spec(sc))


def test_disturbances_act_on_the_joint(write_scenario):
    dist = '[[disturbances]]\nkind = "joint_torque"\njoint = "S"\nstart = 0.2\nend = 0.4\ntorque = 20.0\n'
    sc = _scenario(write_scenario, dist, duration=0.6)
    r = simulate_mjpid(sc, _mj_spec(sc))
    assert abs(r.p[400, 0] - sc.initial[0]) > 1e-4  # pushed away from the hold
    assert r.f[399, 0] < -5.0  # and the PID pushes back


def test_disableactuator_does_not_cut_a_plugin_actuator(write_scenario):
    """Why power cuts use forcerange = [0, 0]: MuJoCo 4.0.1's disableactuator keeps the force."""
    arm = _scenario(write_scenario, STEP_S.format(by=2.0)).arm
    model = pid_model(arm, arm.default_gains)
    data = mujoco.MjData(model)
    data.qpos[arm.qpos_adr] = arm.configurations["A"]
    data.ctrl[:] = arm.configurations["A"]
    data.ctrl[0] += math.radians(15.0)
    model.opt.disableactuator = 1  # group 0: every actuator
    mujoco.mj_step(model, data)
    disabled_force = data.actuator_force[0]
    model.opt.disableactuator = 0
    model.actuator_forcerange[0] = [0.0, 0.0]
    mujoco.mj_step(model, data)
    assert disabled_force == pytest.approx(30.0)  # still applied; only the integral froze
    assert data.actuator_force[0] == 0.0 and data.qfrc_actuator[arm.dof_adr[0]] == 0.0


# --- the <pid> actuator element (actuator = "element") ----------------------------------------


def test_one_pid_element_has_two_controls_by_default():
    """Why a bare <pid> gives nu == 2: nu counts controls; its default input is "pos vel"."""
    body = '<worldbody><body><joint name="j"/><geom size="0.1" mass="1"/></body></worldbody>'
    act = '<actuator><pid joint="j" kp="100" ki="10" kv="5" imax="3" forcerange="-5 5"{}/></actuator>'
    m = mujoco.MjModel.from_xml_string(f"<mujoco>{body}{act.format('')}</mujoco>")
    assert (m.nu, m.nactuator, m.na) == (2, 1, 1)
    assert m.actuator_ctrlnum[0] == 2
    assert m.actuator_ctrlspec[0] == mujoco.mjtCtrlInput.mjINPUT_POS | mujoco.mjtCtrlInput.mjINPUT_VEL
    # the shortcut's table: dynprm = imax (on the state), gainprm = ki, biasprm = [0, -kp, -kv]
    assert m.actuator_dyntype[0] == mujoco.mjtDyn.mjDYN_PID and m.actuator_gaintype[0] == mujoco.mjtGain.mjGAIN_PID
    assert m.actuator_dynprm[0, 0] == 3.0 and m.actuator_gainprm[0, 0] == 10.0
    np.testing.assert_array_equal(m.actuator_biasprm[0, :3], [0.0, -100.0, -5.0])
    pos_only = act.format(' input="pos"')
    m = mujoco.MjModel.from_xml_string(f"<mujoco>{body}{pos_only}</mujoco>")
    assert (m.nu, m.nactuator) == (1, 1)


def test_element_model_maps_the_gains(write_scenario):
    arm = _scenario(write_scenario, STEP_S.format(by=2.0)).arm
    g = arm.default_gains
    model = pid_model(arm, g, actuator="element")
    assert model.nu == model.nactuator == 6 and model.na == 6 and model.nplugin == 0
    assert (model.actuator_plugin == -1).all() and (model.actuator_ctrlnum == 1).all()
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], g["L"])
    np.testing.assert_array_equal(model.actuator_biasprm[:, 1], -g["K"])
    np.testing.assert_array_equal(model.actuator_biasprm[:, 2], -g["B"])
    np.testing.assert_allclose(model.actuator_dynprm[:, 0], g["F"] / g["L"], rtol=1e-15)  # imax on the state
    np.testing.assert_allclose(model.actuator_forcerange[:, 1], g["F"])
    assert model.actuator_forcelimited.all() and not model.actuator_ctrllimited.any()
    assert not model.actuator_actearly.any()
    for j, name in enumerate(arm.joint_names):
        assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, j) == name
    # imax = inf: unclamped (0 in the element); imax = 0: no integral at all
    imax = np.full(6, math.inf)
    imax[1] = 0.0
    model = pid_model(arm, g, imax=imax, actuator="element")
    assert model.actuator_dynprm[0, 0] == 0.0 and model.actuator_actnum[1] == 0 and model.na == 5
    with pytest.raises(ValueError, match="actuator must be one of"):
        pid_model(arm, g, actuator="motor")
    assert ACTUATORS == ("plugin", "element")


def test_element_tracks_a_small_step_within_the_limit(write_scenario):
    sc = _scenario(write_scenario, STEP_S.format(by=2.0))
    r = simulate_mjpid(sc, _mj_spec(sc, actuator="element"))
    assert r.status == "ok" and r.t.size == 1001 and "<pid> element" in r.meta["actuator"]
    assert np.abs(r.p[0] - np.asarray(sc.initial)).max() < 1e-9  # gravity preload: at rest
    np.testing.assert_allclose(r.f[0], sc.arm.gravity_torque(np.asarray(sc.initial)), atol=1e-6)
    assert math.degrees(abs(r.e[-1, 0])) < 0.1
    assert (np.abs(r.f) <= r.F * (1 + 1e-12)).all()
    np.testing.assert_array_equal(r.applied, r.f)
    with pytest.raises(ValueError, match="actuator must be one of"):
        simulate_mjpid(sc, _mj_spec(sc, actuator="Element"))


def test_element_power_cut_zeroes_the_torque_and_leaks_no_implicit_damping(write_scenario):
    cut = '[[power_cuts]]\nstart = 0.3\nend = 0.5\njoints = ["S"]\n'
    sc = _scenario(write_scenario, STEP_S.format(by=15.0) + cut)
    r = simulate_mjpid(sc, _mj_spec(sc, actuator="element"))
    off = r.power_off[:, 0]
    assert off.sum() == 200 and (r.applied[off, 0] == 0.0).all()
    assert np.abs(r.f[off, 0]).max() > 1.0
    np.testing.assert_array_equal(r.applied[~off], r.f[~off])
    assert (np.abs(r.f) <= r.F * (1 + 1e-12)).all() and np.abs(r.f[:, 0]).max() == pytest.approx(30.0)
    # The element's kv is implicit under implicitfast; with forcerange [0, 0] it must not damp:
    # every joint cut, the element's arm moves exactly like the (explicit) plugin's.
    arm = sc.arm
    qs = []
    for actuator in ACTUATORS:
        model = pid_model(arm, arm.default_gains, actuator=actuator)
        model.actuator_forcerange[:] = 0.0
        data = mujoco.MjData(model)
        data.qpos[arm.qpos_adr] = arm.configurations["A"]
        data.qvel[arm.dof_adr] = 0.5
        for _ in range(100):
            mujoco.mj_step(model, data)
        qs.append(data.qpos[arm.qpos_adr].copy())
    assert np.abs(qs[0] - qs[1]).max() < 1e-12 and np.abs(qs[0] - arm.configurations["A"]).max() > 0.01


def test_element_against_plugin_on_the_15_deg_step(write_scenario):
    """Fig. 9's step (K=1e4, B=20, L=2e4, F=30): close to the plugin, not equal; why, exactly."""
    sc = _scenario(write_scenario, STEP_S.format(by=15.0), duration=2.0)
    plug = simulate_mjpid(sc, _mj_spec(sc))
    elem = simulate_mjpid(sc, _mj_spec(sc, label="MJ-PID element", actuator="element"))
    rows = {r.label: summarize(r)["joints"]["S"] for r in (plug, elem)}
    for label, m in rows.items():
        print(f"{label}: overshoot {m['overshoot_deg']:.4f} deg, saturated {m['sat_s']:.3f} s")
    dp = np.degrees(np.abs(elem.p[:, 0] - plug.p[:, 0])).max()
    print(f"max |p_element - p_plugin| on S: {dp:.4f} deg")
    assert 1e-4 < dp < 0.1  # measured 0.030 deg (MuJoCo 4.0.1)
    assert rows["MJ-PID element"]["overshoot_deg"] == pytest.approx(rows["MJ-PID"]["overshoot_deg"], abs=0.05)
    assert rows["MJ-PID element"]["sat_s"] == pytest.approx(rows["MJ-PID"]["sat_s"], abs=0.005)
    # The whole difference: the I term one step late (actearly), stop-not-clip at imax (actrange
    # clips) and kv implicit under implicitfast (Euler). Remove all three: same law to rounding.
    arm, g = sc.arm, _run_gains_like(sc)
    series = []
    for actuator in ACTUATORS:
        model = pid_model(arm, g, actuator=actuator)
        model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        if actuator == "element":
            model.actuator_actearly[:] = True
            model.actuator_actlimited[:] = True
            bound = g["F"] / g["L"]
            model.actuator_actrange[:] = np.column_stack([-bound, bound])
        data = mujoco.MjData(model)
        p0 = arm.configurations["A"]
        data.qpos[arm.qpos_adr] = p0
        data.ctrl[:] = p0
        data.ctrl[0] += math.radians(15.0)
        data.act[:] = arm.gravity_torque(p0) / g["L"]
        p = np.empty((800, 6))
        for k in range(800):  # through saturation, the clamp and the overshoot
            mujoco.mj_step(model, data)
            p[k] = data.qpos[arm.qpos_adr]
        series.append(p)
    assert np.abs(series[0] - series[1]).max() < 1e-9


def _run_gains_like(sc) -> dict[str, np.ndarray]:
    """The arm's default gains with the scenario's first controller's on the compared joint S."""
    g = {k: v.copy() for k, v in sc.arm.default_gains.items()}
    for name in ("K", "B", "L", "F"):
        g[name][0] = sc.controllers[0].params[name][0]
    return g


# The batched path (mujoco.batch, split at input changes) against the reference Python loop.
CUT_AND_PUSH = (
    STEP_S.format(by=10.0)
    + '[[power_cuts]]\nstart = 0.25\nend = 0.45\njoints = ["S"]\n'
    + "[[power_cuts]]\nstart = 0.5\nend = 0.55\n"
    + '[[disturbances]]\nkind = "joint_torque"\njoint = "L"\nstart = 0.3\nend = 0.6\ntorque = 15.0\n'
    + '[[disturbances]]\nkind = "body_force"\nbody = "B_link"\nstart = 0.35\nend = 0.4\nforce = [0.0, -150.0, 0.0]\n'
    + '[[disturbances]]\nkind = "body_force"\nbody = "B_link"\nstart = 0.38\nend = 0.42\nforce = [40.0, 0.0, 0.0]\n'
)


def _assert_same_series(new, ref):
    assert (new.status, new.reason, new.events) == (ref.status, ref.reason, ref.events)
    assert new.t.shape == ref.t.shape
    np.testing.assert_allclose(new.p, ref.p, rtol=0, atol=1e-9)  # rad
    np.testing.assert_allclose(new.v, ref.v, rtol=0, atol=1e-9)  # rad/s
    np.testing.assert_allclose(new.f, ref.f, rtol=0, atol=1e-6)  # N·m
    np.testing.assert_allclose(new.applied, ref.applied, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(new.power_off, ref.power_off)
    np.testing.assert_array_equal(new.saturated, ref.saturated)
    np.testing.assert_array_equal(new.p_d, ref.p_d)


@pytest.mark.parametrize("actuator", ACTUATORS)
def test_batched_path_equals_the_reference_loop_through_cuts_and_disturbances(write_scenario, actuator):
    sc = _scenario(write_scenario, CUT_AND_PUSH, duration=0.8)
    spec = _mj_spec(sc, actuator=actuator)
    new, ref = simulate_mjpid(sc, spec), simulate_mjpid_reference(sc, spec)
    _assert_same_series(new, ref)
    off = ref.power_off[:, 0]
    assert off.sum() == 250 and (new.applied[off, 0] == 0.0).all()
    assert np.abs(new.f[off, 0]).max() > 1.0  # f is the PID's output before the cut, as in the loop
    assert np.abs(new.p[600, 1] - new.p[299, 1]) > 1e-4  # the disturbances moved the arm


def test_one_batch_of_different_runs_equals_each_run_alone(write_scenario):
    """Gains, variants, cuts and durations differ within one call; each equals its reference."""
    long = _scenario(write_scenario, CUT_AND_PUSH, duration=0.8)
    short = _scenario(write_scenario, STEP_S.format(by=-5.0), duration=0.3)
    runs = [
        (long, _mj_spec(long)),
        (short, _mj_spec(short, label="soft", K=3000.0, L=5000.0)),
        (long, _mj_spec(long, label="element", actuator="element")),
        (short, _mj_spec(short, label="no I", L=0.0)),
        (long, _mj_spec(long, label="tight", F=10.0, imax=5.0)),
    ]
    for new, (sc, spec) in zip(simulate_mjpid_many(runs, nthread=2), runs, strict=True):
        assert new.label == spec.label
        _assert_same_series(new, simulate_mjpid_reference(sc, spec))


@pytest.mark.parametrize("actuator", ACTUATORS)
def test_stretches_of_any_length_give_the_same_series(write_scenario, monkeypatch, actuator):
    """The rollouts split every STRETCH samples (for stop requests): where they split changes no bit."""
    from psmc_sim.sim import mjpid

    sc = _scenario(write_scenario, CUT_AND_PUSH, duration=0.8)
    spec = _mj_spec(sc, actuator=actuator)
    ref = simulate_mjpid_reference(sc, spec)
    for stretch in (7, 1):
        monkeypatch.setattr(mjpid, "STRETCH", stretch)
        (new,) = simulate_mjpid_many([(sc, spec)])
        for name in ("p", "v", "f", "applied"):
            np.testing.assert_array_equal(getattr(new, name), getattr(ref, name), err_msg=f"{name}, STRETCH {stretch}")


def test_batched_path_ends_a_diverging_run_where_the_loop_does(write_scenario):
    """A push no motor could cause: the same end sample and reason as the reference loop."""
    kick = '[[disturbances]]\nkind = "joint_torque"\njoint = "U"\nstart = 0.2\nend = 0.5\ntorque = 5000.0\n'
    sc = _scenario(write_scenario, kick, duration=0.5)
    spec = _mj_spec(sc)
    new, ref = simulate_mjpid(sc, spec), simulate_mjpid_reference(sc, spec)
    assert ref.status == "diverged"
    _assert_same_series(new, ref)
