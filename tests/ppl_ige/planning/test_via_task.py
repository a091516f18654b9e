"""The via-point reach (curved paths): its derivatives against finite differences of its own
cost, its plan through the via-point, and weight zero as the plain reach."""

from __future__ import annotations

import numpy as np
import pytest

import ppl_ige as ige
from ppl_ige.physics.point_hand import PointHandDescription, build_point_hand
from ppl_ige.planning.tasks import ReachTask
from ppl_ige.planning.tasks.via import ViaOffsetReachTask

START = np.array([0.0, 0.0, 0.0])
TARGETS = np.array([[0.30, 0.0, 0.0], [0.0, 0.25, 0.05]])
OFFSET = np.array([0.0, 0.0, 0.04])
T = 20


@pytest.fixture(scope="module")
def body():
    return build_point_hand(PointHandDescription(), START, 20.0, T)


def test_the_via_terms_derivatives_match_finite_differences(body):
    task = ViaOffsetReachTask("hand", TARGETS, offset=OFFSET, via_weight=50.0, tolerance=None)
    plain = ReachTask("hand", TARGETS, tolerance=None)
    rng = np.random.default_rng(1)
    X = np.repeat(body.start[None, None], T + 1, axis=1).repeat(2, axis=0)
    X[:, 1:, :3] += 0.05 * rng.standard_normal((2, T, 3))  # positions off the line, the start fixed
    U = 0.2 * rng.standard_normal((2, T, body.nu))
    idx = np.arange(2)
    tv = task.via_frame(T)
    lx, _, lxx, _, _ = task.derivatives(body, X, U, idx)
    px, _, pxx, _, _ = plain.derivatives(body, X, U, idx)
    g, H = lx - px, lxx - pxx  # the via term's own gradient and Hessian
    assert np.abs(g[:, np.arange(T + 1) != tv]).max() == 0.0
    eps = 1e-6
    for n in range(2):
        for q in range(3):  # the site is at qpos: the via term is exactly quadratic in it
            Xp, Xm = X.copy(), X.copy()
            Xp[n, tv, q] += eps
            Xm[n, tv, q] -= eps
            fd = (task.cost(body, Xp, U, idx)[n] - plain.cost(body, Xp, U, idx)[n]
                  - task.cost(body, Xm, U, idx)[n] + plain.cost(body, Xm, U, idx)[n]) / (2 * eps)
            assert fd == pytest.approx(g[n, tv, q], rel=1e-6, abs=1e-9)
            dg = (task.derivatives(body, Xp, U, idx)[0] - task.derivatives(body, Xm, U, idx)[0])[n, tv, :3]
            np.testing.assert_allclose(dg / (2 * eps), H[n, tv, :3, q], rtol=1e-6, atol=1e-6)


def test_the_plan_passes_the_via_point_across_its_line_and_still_arrives(body):
    with ige.handlers.cache():
        curved = ige.plan(body, ViaOffsetReachTask("hand", TARGETS, offset=OFFSET, via_weight=1e4))
        straight = ige.plan(body, ReachTask("hand", TARGETS))
    tv = ViaOffsetReachTask("hand", TARGETS, offset=OFFSET).via_frame(T)
    for k, g in enumerate(TARGETS):
        line = (g - START) / np.linalg.norm(g - START)
        P = np.eye(3) - np.outer(line, line)
        across = P @ (curved.states[k, tv, :3] - START)
        np.testing.assert_allclose(across, P @ OFFSET, atol=2e-5)  # measured 3 um
        assert np.linalg.norm(P @ (straight.states[k, tv, :3] - START)) < 2e-5  # measured 5 um
        assert np.linalg.norm(curved.states[k, -1, :3] - g) < 0.01


def test_weight_zero_is_the_plain_reach(body):
    with ige.handlers.cache():
        a = ige.plan(body, ViaOffsetReachTask("hand", TARGETS, offset=OFFSET, via_weight=0.0))
        b = ige.plan(body, ReachTask("hand", TARGETS))
    np.testing.assert_allclose(a.states, b.states, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, message",
    [({"offset": [0.0, 0.1]}, "offset"), ({"offset": [np.nan, 0, 0]}, "offset"), ({"phase": 1.0}, "phase"),
     ({"phase": 0.0}, "phase"), ({"via_weight": -1.0}, "via_weight")],
)
def test_bad_via_settings_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ViaOffsetReachTask("hand", TARGETS, **{"offset": OFFSET, **kwargs})


BEND = (0.12, -0.09)
UP = np.array([0.0, 1.0, 0.1])


def _bend_by_hand(g, start=START, up=UP, bend=BEND):
    """The offset of a reach in its own frame, written out: up across the line, then its side."""
    d = np.linalg.norm(g - start)
    line = (g - start) / d
    u = up - (up @ line) * line
    u = u / np.linalg.norm(u)
    return d * (bend[0] * u + bend[1] * np.cross(line, u))


def test_a_bend_is_the_offset_of_each_reach_in_its_own_frame(body):
    task = ViaOffsetReachTask("hand", TARGETS, bend=BEND, up=UP, via_weight=1e4)
    by_hand = np.array([_bend_by_hand(g) for g in TARGETS])
    np.testing.assert_allclose(task.offsets(np.repeat(START[None], 2, 0), TARGETS), by_hand, atol=1e-15)
    # a reach bends, in its own frame, as a world offset written out for it alone
    with ige.handlers.cache():
        bent = ige.plan(body, task)
        for k, g in enumerate(TARGETS):
            one = ige.plan(body, ViaOffsetReachTask("hand", g[None], bend=BEND, up=UP, via_weight=1e4))
            alone = ige.plan(body, ViaOffsetReachTask("hand", g[None], offset=by_hand[k], via_weight=1e4))
            np.testing.assert_allclose(one.states[0], alone.states[0], atol=1e-12)
    tv = task.via_frame(T)
    for k, g in enumerate(TARGETS):
        line = (g - START) / np.linalg.norm(g - START)
        P = np.eye(3) - np.outer(line, line)
        np.testing.assert_allclose(P @ (bent.states[k, tv, :3] - START), by_hand[k], atol=2e-5)


def test_a_bend_scales_with_the_reach():
    task = ViaOffsetReachTask("hand", TARGETS, bend=BEND, up=UP)
    near, far = np.array([[0.1, 0.0, 0.0]]), np.array([[0.3, 0.0, 0.0]])
    np.testing.assert_allclose(task.offsets(START[None], far), 3 * task.offsets(START[None], near),
                               atol=1e-15)


@pytest.mark.parametrize(
    "kwargs, message",
    [({"bend": BEND, "up": UP, "offset": OFFSET}, "not both"), ({"bend": BEND}, "needs up"),
     ({"bend": (0.1, 0.2, 0.3), "up": UP}, "bend"), ({"bend": (2.0, 0.0), "up": UP}, "bend"),
     ({"bend": BEND, "up": (0, 0, 0)}, "needs up")],
)
def test_bad_bends_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ViaOffsetReachTask("hand", TARGETS, **kwargs)
