"""Figures of goal inference from reaching, after the report's Figs. 1b, 2, 3, 4 and 5.

Functions return the figure (or write it to ``path``); scripts and the command line use
matplotlib's Agg backend, notebooks their inline one. Grid layout in every 4x4 figure: the
actor's view from behind and above: row 0 (nearest the body) at the bottom, column 0 (the
left hand's side) on the left; target index ``row * 4 + col``.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .scene import N_COLS, N_ROWS, N_TARGETS, target_row_col

__all__ = [
    "target_colors",
    "plot_target_posterior",
    "plot_repeats",
    "plot_sixteen",
    "plot_heatmaps",
    "render_scene",
    "draw_scene",
    "plot_summary",
]


def target_colors() -> np.ndarray:
    """(16, 4) RGBA colours: hue by column, shade by row (the report's Red/Blue/White families)."""
    base = plt.get_cmap("tab10")([3, 0, 2, 4])[:, :3]            # red, blue, green, purple by column
    out = np.empty((N_TARGETS, 4))
    for k in range(N_TARGETS):
        row, col = target_row_col(k)
        shade = 0.35 + 0.65 * (1 - row / (N_ROWS - 1))
        out[k, :3] = 1 - shade * (1 - base[col])
        out[k, 3] = 1.0
    return out


def plot_target_posterior(probs, true_target=None, ax=None, dt=None, title=None, legend="auto"):
    """P(target | frames 0..t) against t, one line per target, the true target bold (Fig. 1b).

    :param probs: (n, 16) posterior per frame.
    :param dt: seconds per frame (x axis in seconds if given, else frames).
    :param legend: True (every target), False, or "auto" (the targets that reach P > 0.25).
    """
    probs = np.asarray(probs)
    ax = plt.gca() if ax is None else ax
    t = np.arange(len(probs)) * (dt or 1)
    colors = target_colors()
    peak = probs.max(0)
    shown = [k for k in range(probs.shape[1]) if legend is True or (legend == "auto" and peak[k] > 0.25)]
    for k in range(probs.shape[1]):
        bold = k == true_target
        label = f"target {k} (row {k // 4}, col {k % 4})" + (", true" if bold else "")
        ax.plot(t, probs[:, k], color="black" if bold else colors[k], lw=2.6 if bold else 0.9,
                zorder=3 if bold else 2, label=label if k in shown else None)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlim(t[0], t[-1] if len(t) > 1 else 1)
    ax.set_xlabel("time (s)" if dt else "frame")
    ax.set_ylabel("P(target)")
    if title:
        ax.set_title(title, fontsize=9)
    if shown:
        ax.legend(fontsize=7, ncol=4 if len(shown) > 6 else 1, loc="center right")
    return ax


def plot_repeats(probs_list, true_target, ax=None, title=None):
    """Several reaches to one target: P(true target) bold, the others thin (Fig. 3)."""
    ax = plt.gca() if ax is None else ax
    colors = target_colors()
    for probs in probs_list:
        probs = np.asarray(probs)
        for k in range(probs.shape[1]):
            if k != true_target:
                ax.plot(probs[:, k], color=colors[k], lw=0.5, alpha=0.6)
    for probs in probs_list:
        ax.plot(np.asarray(probs)[:, true_target], color="black", lw=2.2)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("frame")
    ax.set_ylabel("P(target)")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def _grid_axes(fig, nrows=N_ROWS, ncols=N_COLS, **kw):
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return {(r, c): axes[nrows - 1 - r, c] for r in range(nrows) for c in range(ncols)}


def plot_sixteen(posteriors: dict, path=None, suptitle=None):
    """One reach to each of the 16 targets, each subplot where its target lies (Fig. 5).

    :param posteriors: target index -> (n, 16) posterior per frame.
    """
    fig = plt.figure(figsize=(11, 8.5))
    axes = _grid_axes(fig, sharex=True, sharey=True)
    for k in range(N_TARGETS):
        ax = axes[target_row_col(k)]
        if k in posteriors:
            plot_target_posterior(posteriors[k], k, ax=ax, legend=False)
        ax.set_title(f"target {k} (row {k // 4}, col {k % 4})", fontsize=8)
        ax.label_outer()
    fig.suptitle(suptitle or "P(target) over frames, one reach per target (true target bold); "
                 "layout = table, row 0 nearest the body at the bottom", fontsize=10)
    fig.tight_layout()
    return _finish(fig, path)


def plot_heatmaps(probs, frames=(25, 35, 45), true_target=None, path=None, axes=None):
    """The posterior as a 4x4 heatmap over the table at chosen frames (Fig. 4)."""
    probs = np.asarray(probs)
    own = axes is None
    if own:
        fig, axes = plt.subplots(1, len(frames), figsize=(3.2 * len(frames), 3.2), squeeze=False)
        axes = axes[0]
    for ax, f in zip(axes, frames):
        grid = probs[f].reshape(N_ROWS, N_COLS)
        im = ax.imshow(grid, origin="lower", vmin=0, vmax=max(grid.max(), 1e-9), cmap="magma")
        for r in range(N_ROWS):
            for c in range(N_COLS):
                ax.text(c, r, f"{grid[r, c]:.2f}", ha="center", va="center", fontsize=7,
                        color="white" if grid[r, c] < 0.6 * grid.max() else "black")
        if true_target is not None:
            r, c = target_row_col(true_target)
            ax.add_patch(plt.Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, ec="cyan", lw=2.5))
        ax.set_xticks(range(N_COLS))
        ax.set_yticks(range(N_ROWS))
        ax.set_xlabel("column (0 = left hand's side)")
        ax.set_ylabel("row (0 = nearest)")
        ax.set_title(f"frame {f}", fontsize=9)
        plt.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    if own:
        fig.tight_layout()
        return _finish(fig, path)
    return axes


def render_scene(scene, qpos=None, camera="behind", width=640, height=480, highlight=None):
    """A picture of the arm, table and targets from MuJoCo's offscreen renderer, (H, W, 3) uint8.

    Headless machines need an offscreen OpenGL: set ``MUJOCO_GL=osmesa`` (``apt-get install
    libosmesa6``) or ``egl`` before ``mujoco`` is first imported.

    :param qpos: joint angles to draw (default the scene's start pose).
    :param camera: "behind" (a free camera behind and above the actor, so the picture has
        the grid layout of the 4x4 figures: row 0 at the bottom, column 0 on the left) or a
        camera of the body ("front", "side").
    :param highlight: a target index to draw larger, in yellow.
    """
    import mujoco

    model = scene.body.model
    data = mujoco.MjData(model)
    data.qpos[:] = scene.start_pose if qpos is None else np.asarray(qpos)
    mujoco.mj_forward(model, data)
    light = model.vis.headlight
    saved = (light.ambient.copy(), light.diffuse.copy(), model.site_size.copy(), model.site_rgba.copy())
    light.ambient[:] = 0.25
    light.diffuse[:] = 0.35
    if highlight is not None:
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"target_{int(highlight)}")
        if sid >= 0:
            model.site_size[sid, 0] *= 1.8
            model.site_rgba[sid] = [1.0, 0.85, 0.1, 1.0]
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    try:
        with mujoco.Renderer(model, height=height, width=width) as renderer:
            if camera == "behind":
                cam = mujoco.MjvCamera()
                cam.lookat[:] = scene.targets.mean(0) + np.array([0.02, 0.0, 0.0])
                cam.distance, cam.azimuth, cam.elevation = 1.45, 0.0, -72.0
                renderer.update_scene(data, camera=cam)
            else:
                renderer.update_scene(data, camera=camera)
            return renderer.render().copy()
    finally:
        light.ambient[:], light.diffuse[:] = saved[0], saved[1]
        model.site_size[:], model.site_rgba[:] = saved[2], saved[3]


def draw_scene(ax, scene, probs=None, qpos=None, highlight=None, view="behind"):
    """The arm, table and targets drawn with matplotlib from the model's kinematics, no OpenGL needed.

    The shapes are the model's geoms placed by ``mj_kinematics`` and projected orthographically
    (:func:`~ppl_ige.models.reaching.drawing.draw_body`; ``view="behind"``: from above, as the
    actor sees the table, the layout of the 4x4 figures); the links are the line through the
    shoulder, elbow, wrist and hand sites; each target is a dot in its colour, its area growing with
    its posterior at the last frame of ``probs``, ``highlight`` ringed.

    :param probs: (n, 16) the posterior per frame, or None (targets all one size).
    :param qpos: joint angles to draw (default the scene's start pose).
    :returns: the :class:`~ppl_ige.models.reaching.drawing.BodyGeometry` drawn.
    """
    from .drawing import draw_body, project

    qpos = scene.start_pose if qpos is None else np.asarray(qpos)
    geometry = draw_body(ax, scene.body.model, qpos, view, tracked=scene.sites,
                         skip_sites=lambda name: name.startswith("target_"))
    uv = project(scene.targets, view)
    last = np.full(len(uv), 1.0 / len(uv)) if probs is None else np.asarray(probs)[-1]
    colours = target_colors()
    ax.scatter(uv[:, 0], uv[:, 1], s=18 + 420 * last, c=colours[: len(uv)], edgecolors="k", linewidths=0.5,
               zorder=7, label="targets (area: P at the last frame)")
    for k, (u, v) in enumerate(uv):
        ax.annotate(str(k), (u, v), textcoords="offset points", xytext=(5, 4), fontsize=6, zorder=8)
    if highlight is not None:
        u, v = uv[int(highlight)]
        ax.scatter([u], [v], s=260, facecolors="none", edgecolors="gold", linewidths=2.0, zorder=8)
    ax.autoscale_view()
    ax.axis("off")
    return geometry


def plot_summary(scene, probs, true_target=None, frames=(25, 35, 45), final_qpos=None, path=None,
                 title=None):
    """The README figure: the scene, P(target) over frames, heatmaps at three frames.

    The scene is MuJoCo's render (:func:`render_scene`) where an OpenGL context is; where none is
    (a headless machine without OSMesa or EGL), the arm at ``final_qpos``, the table and the
    targets sized by the last frame's posterior are drawn from the kinematics (:func:`draw_scene`)
    and one line under the figure says how to get the rendered view.
    """
    from .drawing import GL_HINT

    fig = plt.figure(figsize=(13, 6.6))
    gs = fig.add_gridspec(2, 3, height_ratios=[1.25, 1])
    ax_img = fig.add_subplot(gs[0, 0])
    try:
        image = render_scene(scene, qpos=final_qpos, highlight=true_target)
    except Exception as e:  # no OpenGL context (NullFunctionError, AttributeError, FatalError...): draw it
        draw_scene(ax_img, scene, probs, qpos=final_qpos, highlight=true_target)
        ax_img.set_title("the arm and the 16 targets, from above (mj_kinematics)", fontsize=9)
        fig.text(0.01, 0.004, f"No OpenGL here ({type(e).__name__}): the arm is drawn from its kinematics; "
                 f"{GL_HINT}.", fontsize=8, ha="left", va="bottom", color="0.25")
    else:
        ax_img.imshow(image)
        ax_img.set_title("the arm, the table and the 16 targets (MuJoCo)", fontsize=9)
        ax_img.axis("off")
    ax_p = fig.add_subplot(gs[0, 1:])
    plot_target_posterior(probs, true_target, ax=ax_p, dt=None,
                          title=title or "P(target | hand so far), true target bold")
    heat_axes = [fig.add_subplot(gs[1, i]) for i in range(3)]
    valid = [f for f in frames if f < len(probs)]
    plot_heatmaps(probs, valid, true_target, axes=heat_axes[: len(valid)])
    for ax in heat_axes[len(valid):]:
        ax.axis("off")
    fig.tight_layout(rect=(0, 0.025, 1, 1))
    return _finish(fig, path)


def _finish(fig, path):
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path
    return fig
