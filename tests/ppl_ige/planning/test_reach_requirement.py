"""ReachTask's body-scaled weights and the planner's reaching requirement, against the closed-form
LQ solution of an exactly linear point mass; targets out of reach on the built-in arm."""

import warnings

import numpy as np
import pytest

from ppl_ige.physics import ArmDescription, build_arm
from ppl_ige.planning import ILQG, ReachTask
from tests.ppl_ige.planning.test_ilqg import DT, HEIGHT, MASS, linear_model, lq_by_least_squares, point_mass

T = 20


def _final_error(x0, goal, U):
    A, B = linear_model()
    x = x0.copy()
    for u in U:
        x = A @ x + B @ u
    return float(np.linalg.norm(x[:2] - goal[:2]))


def test_default_weights_are_the_scaled_lq_problem():
    """Unlimited slides of mass m: control scale s = m 4 / tau^2 (rule 3), so c = 1 / s^2;
    w = 100 / d^2 with d the distance to travel; v = tau^2."""
    body = point_mass()
    goal = np.array([0.6, 0.4, HEIGHT])
    tau = T * DT
    c = 1.0 / (MASS * 4 / tau**2) ** 2
    d = np.linalg.norm(goal[:2] - body.start[:2])
    task = ReachTask("p", goal, tolerance=None)
    plan = ILQG(tol_fun=1e-12, tol_grad=1e-9, derivative_skip=3)(body, task)
    np.testing.assert_allclose(plan.controls, lq_by_least_squares(body.start, goal, T, c, 100 / d**2, tau**2),
                               atol=1e-6)
    assert plan.reached and plan.out_of_reach == 0


def test_a_plan_that_stops_short_is_reinforced_until_it_reaches():
    """With a weak final weight the LQ optimum stops centimetres short; the planner multiplies the
    weight by 10 until the closed-form error is within 1 cm, and returns that LQ optimum."""
    body = point_mass()
    goal = np.array([0.6, 0.4, HEIGHT])
    wu, wp, wv = 0.01, 0.05, 1.0
    errors = [_final_error(body.start, goal, lq_by_least_squares(body.start, goal, T, wu, wp * 10**k, wv))
              for k in range(5)]
    rounds = next(k for k, e in enumerate(errors) if e <= 0.01)
    assert errors[0] > 0.05 and rounds >= 2, "the case must need reinforcing"
    task = ReachTask("p", goal, control_weight=wu, position_weight=wp, velocity_weight=wv, scaling="none")
    plan = ILQG(tol_fun=1e-12, tol_grad=1e-9, derivative_skip=3)(body, task)
    assert plan.reached and plan.converged
    np.testing.assert_allclose(plan.final_error, errors[rounds], atol=1e-6)
    np.testing.assert_allclose(
        plan.controls, lq_by_least_squares(body.start, goal, T, wu, wp * 10**rounds, wv), atol=1e-6
    )
    with pytest.warns(RuntimeWarning, match=r"did not reach 1 of 1 goals within 1 cm .* final errors"):
        short = ILQG(tol_fun=1e-12, tol_grad=1e-9, max_reinforcements=0)(body, task)
    assert not short.reached and not short.converged
    np.testing.assert_allclose(short.final_error, errors[0], atol=1e-6)


def test_targets_out_of_reach_are_reported_not_pushed():
    arm = build_arm()
    shoulder = np.array(ArmDescription().shoulder)
    far = shoulder + np.array([2.0, 0.0, 0.0])
    near = np.array([0.27, 0.045, 0.78])
    task = ReachTask("hand", np.stack([near, far]))
    with pytest.warns(RuntimeWarning, match=r"1 of 2 goals are out of reach \(flat indices \[1\]\)"):
        plan = ILQG()(arm, task, horizon=40)
    assert plan.reached.tolist() == [True, False] and not plan.converged[1]
    assert plan.out_of_reach[0] == 0 and plan.out_of_reach[1] > 1.0
    assert plan.final_error[1] >= plan.out_of_reach[1] - 1e-6, "no plan gets nearer than reachable"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = ILQG(max_reinforcements=0)(arm, task, horizon=40)
    np.testing.assert_allclose(plan.controls, plain.controls, atol=1e-12)


def test_bad_requirements_raise():
    with pytest.raises(ValueError, match="tolerance"):
        ReachTask("p", np.zeros(3), tolerance=0.0)
    with pytest.raises(ValueError, match="scaling"):
        ReachTask("p", np.zeros(3), scaling="metres")
    with pytest.raises(ValueError, match="reinforcement_factor"):
        ILQG(reinforcement_factor=1.0)
    with pytest.raises(ValueError, match="factors"):
        ReachTask("p", np.zeros(3)).reinforced([0.0])
