"""The solver study's parts on small sizes: the model variant, a run compared with itself, the cost and the hold."""

from __future__ import annotations

import dataclasses
import re

import mujoco
import numpy as np
import pytest
from conftest import BASE, MODEL

from psmc_sim.controllers import registry
from psmc_sim.workflows import solver_study as S

SHORT = BASE.replace("duration = 2.0", "duration = 0.6").replace("t = 0.5", "t = 0.1")
_SOLVER = re.compile(r"""\s*\bsolver\s*=\s*["'][^"']*["']""")


def _saved(model: mujoco.MjModel) -> np.ndarray:
    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf


@pytest.mark.parametrize("solver", ["Newton", "cg"])
def test_a_variant_differs_from_the_shipped_model_only_in_the_solver(tmp_path, solver):
    variant = S.write_solver_variant(MODEL, solver, tmp_path / "model")
    assert variant == tmp_path / "model" / MODEL.name
    shipped = mujoco.MjModel.from_xml_path(str(MODEL))
    model = mujoco.MjModel.from_xml_path(str(variant))
    want = mujoco.mjtSolver.mjSOL_NEWTON if solver == "Newton" else mujoco.mjtSolver.mjSOL_CG
    assert shipped.opt.solver == mujoco.mjtSolver.mjSOL_PGS and model.opt.solver == want
    # The same files, equal but for the solver attribute.
    names = sorted(p.name for p in MODEL.parent.iterdir() if p.is_file())
    assert sorted(p.name for p in variant.parent.iterdir() if p.is_file()) == names
    changed = []
    for name in names:
        a, b = (MODEL.parent / name).read_bytes(), (variant.parent / name).read_bytes()
        if a != b:
            changed.append(name)
            assert _SOLVER.sub("", a.decode()) == _SOLVER.sub("", b.decode()), name
    assert changed == ["upj.xml"]
    # ... and the compiled models are byte for byte the same once the solver is set back.
    assert not np.array_equal(_saved(shipped), _saved(model))
    model.opt.solver = shipped.opt.solver
    np.testing.assert_array_equal(_saved(shipped), _saved(model))


def test_an_option_without_solver_gets_one_and_a_model_without_option_too(tmp_path):
    text, found = S._set_solver('<mujoco>\n  <option timestep="0.002"/>\n</mujoco>', "CG")
    assert found and '<option solver="CG" timestep="0.002"/>' in text
    assert S._set_solver("<mujoco/>", "CG") == ("<mujoco/>", False)
    (tmp_path / "src").mkdir()
    plain = tmp_path / "src" / "m.xml"
    plain.write_text('<mujoco model="m">\n  <worldbody><geom size="0.1"/></worldbody>\n</mujoco>\n')
    out = S.write_solver_variant(plain, "newton", tmp_path / "dst")
    assert mujoco.MjModel.from_xml_path(str(out)).opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    with pytest.raises(ValueError, match="unknown solver"):
        S.write_solver_variant(plain, "Dantzig", tmp_path / "x")


def test_a_solver_compared_with_itself_differs_by_nothing_and_newton_by_little(write_scenario, tmp_path):
    path = write_scenario(SHORT + '[[controllers]]\ntype = "TL-PID"\n', "short.toml")
    runs = {}
    for key, solver in (("a", "PGS"), ("b", "PGS"), ("n", "Newton")):
        scs = S.variant_scenarios([path], solver, tmp_path / key)
        assert scs["short"].model_path.is_relative_to(tmp_path / key)
        got, claims = S.simulate_solver(scs, tmp_path / key / "work", claims=False, nthread=1)
        assert claims is None
        runs[key] = got["short"]
    assert list(runs["a"]) == ["PSMC H=0.2", "TL-PID"]
    same = S.compare_runs(runs["a"], runs["b"], "short")
    assert (same.dp_deg, same.dtau, same.changes) == (0.0, 0.0, ())
    other = S.compare_runs(runs["a"], runs["n"], "short")
    assert other.changes == () and other.dp_run in runs["a"]
    assert 0.0 <= other.dp_deg < 1e-3, other  # a smooth run: the solvers agree closely
    # A run's status change is reported.
    broken = dict(runs["b"])
    broken["TL-PID"] = dataclasses.replace(broken["TL-PID"], status="diverged")
    assert S.compare_runs(runs["a"], broken).changes == ("TL-PID: ok/601 -> diverged/601 samples",)


def test_claims_are_not_evaluated_without_their_scenarios(tmp_path):
    assert S.simulate_solver({}, tmp_path) == ({}, None)


def test_cost_is_positive_with_iteration_counts(write_scenario, tmp_path):
    path = write_scenario(SHORT, "cost.toml")
    costs = S.measure_cost(path, tmp_path / "cost", repeats=1, types=["SMC", "TL-PID"])
    assert [c.case for c in costs] == ["hold (bare loop)", "SMC H=0.2 replay", "TL-PID replay"]
    assert all(c.us_per_step > 0 and np.isfinite(c.us_per_step) for c in costs)
    # PGS always sweeps at least once; SMC's reversing torque makes it sweep more than holding.
    assert all(c.iterations >= 1 for c in costs)
    assert costs[1].iterations > costs[0].iterations
    every = S.cost_loops(path, tmp_path / "every")
    assert len(every) == 1 + len(registry.names()), "the bare loop and every registry type by default"


def test_friction_holds_below_breakaway_and_slides_above(tmp_path):
    arm = S._arm_file(MODEL)
    assert arm == MODEL.parent / "upj.xml"
    creep, slide = S.friction_hold(arm, hold_s=0.5)
    assert creep.shape == (6, 2) and slide.shape == (6,)
    assert (creep >= 0).all() and creep.max() < 0.01  # deg, the tests/arm/test_model.py tolerance
    assert np.abs(slide).max() < 1e-3


def test_main_refuses_an_unknown_solver(capsys):
    assert S.main(["--solvers", "Newton,Simplex"]) == 2
    assert "unknown solver 'Simplex'" in capsys.readouterr().err
