"""Plots of a fit, drawn by ArviZ: the trace of the group parameters, and each subject's beta."""

from __future__ import annotations

import numpy as np

from .generative import derived
from .table import reaches_ends

__all__ = ["fit_idata", "plot_trace", "plot_subject_betas"]


def fit_idata(result):
    """An ``arviz.InferenceData`` of the chosen model's fit in the units people think in:
    ``group_beta`` (exp μ_β), ``beta_sd`` (σ_β of log beta), ``beta`` per subject, and each
    quantity's mean scale, coordinates named by subject label."""
    import arviz as az

    fit = result.fit
    d = derived(fit.flat(), fit.uses_beta)
    chains, draws = next(iter(fit.draws.values())).shape[:2]
    shape = lambda v: np.asarray(v).reshape((chains, draws) + tuple(v.shape[1:]))
    posterior = {f"{q}_scale_mu": shape(fit.flat()["scale_mu"][:, i].exp())
                 for i, q in enumerate(result.ratings.quantities)}
    if fit.uses_beta:
        posterior.update(group_beta=shape(d["group_log_beta"].exp()), beta_sd=shape(fit.flat()["beta_sd"]),
                         beta=shape(d["log_beta"].exp()))
    return az.from_dict(posterior=posterior, coords={"subject": list(result.ratings.subjects)},
                        dims={"beta": ["subject"]})


def plot_trace(result, path: str) -> None:
    """ArviZ's trace plot (density and draws per chain) of the group parameters, into ``path``."""
    import arviz as az
    import matplotlib.pyplot as plt

    idata = fit_idata(result)
    names = [v for v in idata.posterior.data_vars if v != "beta"]
    axes = az.plot_trace(idata, var_names=names, compact=True)
    fig = np.asarray(axes).ravel()[0].figure
    fig.suptitle(f"Experiment {result.experiment}, {result.model}, {result.method}: group parameters")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_subject_betas(result, path: str) -> None:
    """ArviZ's forest plot of every subject's beta (95% intervals), into ``path``."""
    import arviz as az
    import matplotlib.pyplot as plt

    axes = az.plot_forest(fit_idata(result), var_names=["beta"], combined=True, hdi_prob=0.95)
    ax = np.asarray(axes).ravel()[0]
    ax.set_xscale("log")
    beta_range = result.tables[result.model].range
    flags = [reaches_ends(b["interval"], beta_range) for b in result.subject_betas().values()]
    ends = ((beta_range[1], any(high for _, high in flags), "above", "right"),
            (beta_range[0], any(low for low, _ in flags), "below", "left"))
    for node, reached, words, side in ends:
        if reached:         # an interval runs into an end node, which stands for every beta beyond it
            ax.axvline(node, color="0.5", linestyle=":", linewidth=1)
            ax.annotate(f"table's end node ({node:g}):\nevery beta {words}", (node, 1.0), ha=side, va="top",
                        xycoords=("data", "axes fraction"), fontsize=7, color="0.4")
    ax.set_title(f"Experiment {result.experiment}, {result.model}: each subject's beta (95%)")
    ax.figure.tight_layout()
    ax.figure.savefig(path)
    plt.close(ax.figure)
