"""The reach figure with and without OpenGL: the render where a context is, else the arm, its
targets and the posterior drawn from the kinematics, with one line saying how to get the render."""

from __future__ import annotations

import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from ppl_ige.models.reaching import ReachingScene  # noqa: E402
from ppl_ige.models.reaching import plots as RP  # noqa: E402
from ppl_ige.models.reaching.drawing import GL_HINT, body_geometry, project  # noqa: E402


class NullFunctionError(Exception):
    """What PyOpenGL raises where no OpenGL library is loaded (the name is what the figure shows)."""


@pytest.fixture(scope="module")
def scene():
    return ReachingScene.default()


@pytest.fixture(scope="module")
def reach(scene):
    """A pose with the hand out over the table and a posterior that ends on target 13."""
    q = np.array(scene.start_pose)
    q[0] += 0.6
    q[3] -= 0.8
    probs = np.full((50, 16), 1 / 16)
    probs[-1] = 0.2 / 15
    probs[-1, 13] = 0.8
    return q, probs


def _texts(fig):
    return [t.get_text() for t in fig.texts] + [t.get_text() for ax in fig.axes for t in ax.texts]


def test_without_gl_the_arm_and_targets_are_drawn_from_the_kinematics(monkeypatch, scene, reach):
    def no_gl(*args, **kwargs):
        raise NullFunctionError("Attempt to call an undefined function glGetError")

    monkeypatch.setattr(RP, "render_scene", no_gl)
    q, probs = reach
    fig = RP.plot_summary(scene, probs, 13, final_qpos=q)
    ax = fig.axes[0]
    assert not ax.images                                             # no picture: a drawing
    # the links: one line through shoulder, elbow, wrist and hand, where torch's forward
    # kinematics (an independent walk of the body tree) puts those sites, seen from above
    state = np.concatenate([q, np.zeros(scene.body.nv)])
    from ppl_ige.physics.kinematics import Kinematics

    kin = Kinematics(scene.body.model, ("shoulder", "elbow", "wrist", "hand"))
    sites = kin.forward(torch.as_tensor(q)).reshape(-1, 3).numpy()
    expected = np.stack([-sites[:, 1], sites[:, 0]], -1)            # "behind": (-y, x)
    lines = [np.asarray(line.get_xydata()) for line in ax.lines]
    assert any(line.shape == expected.shape and np.allclose(line, expected, atol=1e-9) for line in lines)
    # the hand is where the body's own site positions say (the same pose through ige's Pose)
    hand = scene.body.site_positions(state, "hand")[0]
    assert any(np.allclose(line[-1], [-hand[1], hand[0]], atol=1e-9) for line in lines)
    # the targets: one dot each at the scene's targets, the last frame's MAP the largest
    dots = [c for c in ax.collections if len(c.get_offsets()) == 16]
    assert len(dots) == 1
    behind = np.stack([-scene.targets[:, 1], scene.targets[:, 0]], -1)
    np.testing.assert_allclose(dots[0].get_offsets(), behind)
    assert int(np.argmax(dots[0].get_sizes())) == 13
    # the shapes: every non-plane geom an outline (the arm's three capsules among them)
    n_geoms = sum(int(t) != int(mujoco.mjtGeom.mjGEOM_PLANE) for t in scene.body.model.geom_type)
    assert sum(isinstance(p, Polygon) for p in ax.patches) == n_geoms
    # the posterior panels are still there, and one line says how to get the rendered view
    assert len(fig.axes[1].lines) >= 16
    hint = [t for t in _texts(fig) if GL_HINT in t]
    assert len(hint) == 1 and "NullFunctionError" in hint[0]
    assert "libosmesa6" in GL_HINT and "MUJOCO_GL=osmesa" in GL_HINT and "egl" in GL_HINT
    assert not any("rendering unavailable" in t for t in _texts(fig))
    plt.close(fig)


def test_with_gl_the_render_is_shown_as_before(monkeypatch, scene, reach):
    picture = np.zeros((48, 64, 3), np.uint8)
    picture[10:20, 10:30] = 200
    seen = {}

    def render(scene_, qpos=None, highlight=None, **kwargs):
        seen.update(qpos=qpos, highlight=highlight)
        return picture

    monkeypatch.setattr(RP, "render_scene", render)
    q, probs = reach
    fig = RP.plot_summary(scene, probs, 13, final_qpos=q)
    ax = fig.axes[0]
    assert len(ax.images) == 1 and np.array_equal(ax.images[0].get_array(), picture)
    assert seen["highlight"] == 13 and np.array_equal(seen["qpos"], q)
    assert not ax.patches and not any(GL_HINT in t for t in _texts(fig))
    plt.close(fig)


def test_body_geometry_puts_capsules_where_mujoco_does(scene, reach):
    """A capsule's two ends are its geom centre ± half-length along the geom's z axis, and each
    end of the upper arm is a joint: the shoulder site and the elbow site."""
    q, _ = reach
    geometry = body_geometry(scene.body.model, q)
    model = scene.body.model
    upper = [s for s in geometry.shapes if s["kind"] == "segment" and np.isclose(s["radius"], 0.045)]
    assert len(upper) == 1                                             # ArmDescription.upper_arm_radius
    upper = upper[0]
    ends = upper["points"]
    joints = np.stack([geometry.sites["shoulder"], geometry.sites["elbow"]])
    assert np.allclose(np.sort(np.linalg.norm(ends[:, None] - joints[None], axis=-1).min(0)), 0, atol=1e-9)
    assert np.isclose(np.linalg.norm(ends[1] - ends[0]), 0.32)        # the upper arm's length
    np.testing.assert_allclose(project(ends, "top"), ends[:, :2])
    with pytest.raises(ValueError, match="qpos"):
        body_geometry(model, q[:3])


def test_a_machine_without_opengl_gets_the_drawn_figure(tmp_path, scene, reach):
    """A real failure, not a stand-in: MuJoCo's GLFW backend without a display cannot make a
    context, so the figure is drawn; the line under it names the error and the remedy."""
    q, probs = reach
    np.save(tmp_path / "q.npy", q)
    np.save(tmp_path / "p.npy", probs)
    code = (
        "import matplotlib; matplotlib.use('Agg'); import numpy as np, warnings\n"
        "warnings.simplefilter('ignore')\n"
        "from ppl_ige.models.reaching import ReachingScene\n"
        "from ppl_ige.models.reaching import plots\n"
        "from ppl_ige.models.reaching.drawing import GL_HINT\n"
        f"q = np.load({str(tmp_path / 'q.npy')!r}); p = np.load({str(tmp_path / 'p.npy')!r})\n"
        "fig = plots.plot_summary(ReachingScene.default(), p, 13, final_qpos=q)\n"
        "ax = fig.axes[0]\n"
        "print('IMAGES', len(ax.images), 'LINES', len(ax.lines), 'PATCHES', len(ax.patches))\n"
        "print('HINT', [t.get_text() for t in fig.texts if GL_HINT in t.get_text()])\n"
        f"fig.savefig({str(tmp_path / 'f.png')!r})\n"
    )
    unset = ("DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")
    env = {k: v for k, v in os.environ.items() if k not in unset}
    env["MUJOCO_GL"] = "glfw"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "IMAGES 0 LINES" in out.stdout and "PATCHES 0" not in out.stdout
    assert "for MuJoCo's rendered view" in out.stdout and "No OpenGL here (" in out.stdout
    assert (tmp_path / "f.png").stat().st_size > 20_000
