"""SimConfig's solver options reach MuJoCo Warp, bad values fail with a message naming the option."""

from __future__ import annotations

import mujoco_warp as mjw
import newton
import numpy as np
import pytest

from newton_skate.sim.simulator import SimConfig, SkateSimulator


def test_solver_options_reach_mujoco_warp():
    default = SkateSimulator(SimConfig(num_worlds=1, wheel_model="sphere", device="cpu"))
    opt = default.solver.mjw_model.opt
    assert not int(opt.disableflags) & int(mjw.DisableBit.WARMSTART)
    assert (opt.iterations, opt.ls_iterations) == (3, 5)  # from mjlab's 10 / 20: benchmarks/README.md
    assert int(opt.solver) == int(mjw.SolverType.NEWTON) and int(opt.cone) == int(mjw.ConeType.PYRAMIDAL)
    assert default.solver.mjw_model.is_sparse  # MuJoCo Warp's auto: sparse above 32 DoFs (the skater has 37)
    dense = SkateSimulator(SimConfig(num_worlds=1, wheel_model="sphere", device="cpu", jacobian="dense"))
    assert not dense.solver.mjw_model.is_sparse

    cfg = SimConfig(num_worlds=1, wheel_model="sphere", device="cpu", solver_iterations=4, ls_iterations=6,
                    solver="cg", cone="elliptic", tolerance=1e-5, ls_tolerance=0.05, warm_start=False)
    opt = SkateSimulator(cfg).solver.mjw_model.opt
    assert int(opt.disableflags) & int(mjw.DisableBit.WARMSTART)
    assert (opt.iterations, opt.ls_iterations) == (4, 6)
    assert int(opt.solver) == int(mjw.SolverType.CG) and int(opt.cone) == int(mjw.ConeType.ELLIPTIC)
    assert opt.tolerance.numpy()[0] == pytest.approx(1e-5)
    assert opt.ls_tolerance.numpy()[0] == pytest.approx(0.05)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("cone", "round", "SimConfig.cone"),
        ("solver", "pgs", "SimConfig.solver"),
        ("jacobian", "blocked", "SimConfig.jacobian"),
        ("solver_iterations", 0, "solver_iterations"),
        ("tolerance", 0.0, "SimConfig.tolerance"),
        ("njmax", 0, "SimConfig.njmax"),
        ("contact_solimp_dmin", 0.99, "contact_solimp_dmin and contact_solimp_dmax"),  # above dmax's 0.95
        ("contact_solimp_dmax", 1.0, "contact_solimp_dmin and contact_solimp_dmax"),
        ("contact_solimp_dmin", float("nan"), "contact_solimp_dmin and contact_solimp_dmax"),
    ],
)
def test_bad_solver_option_names_itself(field, value, message):
    with pytest.raises(ValueError, match=message):
        SkateSimulator(SimConfig(num_worlds=1, wheel_model="sphere", device="cpu", **{field: value}))


def test_contact_solimp_reaches_every_geom_and_survives_shape_updates():
    default = SkateSimulator(SimConfig(num_worlds=2, device="cpu"))
    assert np.allclose(default.solver.mjw_model.geom_solimp.numpy().reshape(-1, 5)[:, :2], [0.9, 0.95])
    sim = SkateSimulator(SimConfig(num_worlds=2, device="cpu", contact_solimp_dmin=0.95, contact_solimp_dmax=0.99))
    solimp = sim.solver.mjw_model.geom_solimp
    assert np.allclose(solimp.numpy().reshape(-1, 5), [0.95, 0.99, 0.001, 0.5, 2.0])
    # the env's domain randomization re-sends shape properties; a value written into MuJoCo Warp alone would be lost
    sim.notify_model_changed(newton.ModelFlags.SHAPE_PROPERTIES)
    assert np.allclose(solimp.numpy().reshape(-1, 5)[:, :2], [0.95, 0.99])
