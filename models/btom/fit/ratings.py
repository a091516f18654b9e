"""People's ratings laid out for a likelihood, and the generative model of one rating.

A rating is an ordinal response on the experiment's Likert scale (Experiment 1: 1..7;
Experiment 2: 0..10). Subject i's rating of option o of quantity q in scenario s is
ordered-logistic (the cumulative-logit model, McCullagh 1980):

    P(y ≤ k) = σ(c_{q,k} - η),   η = a_{i,q} + b_{i,q} m_q(s, o; β_i),
    m_q = (μ_q(s, o; β_i) - centre_q) / spread_q,

where μ is the observer model's posterior (the mean desire level, or the probability of a
belief or an arrangement) at the subject's beta, a the subject's offset, b > 0 its scale,
and c the quantity's increasing cutpoints (``pyro.distributions.OrderedLogistic``). centre
and spread only put every quantity's m near [-1, 1], so one prior fits all.

:class:`Ratings` checks the ratings against the scale and the experiment before anything is
fitted: a rating off the scale or not a whole number, or a scenario the experiment does not
have, is a ``ValueError`` naming it; a subject with no ratings at all is excluded and listed
in :attr:`Ratings.excluded` (never dropped silently); the scenarios the authors left out of
their analysis (Experiment 1's 11, 12, 22, 71, 72) are excluded and listed too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from ..data.files import ANALYSED_EXCLUDED
from ..data.judgments import People

__all__ = ["SCALES", "CENTRE_SPREAD", "Ratings"]

SCALES = {1: (1, 7), 2: (0, 10)}
"""Each experiment's rating scale (lowest, highest), whole numbers."""
CENTRE_SPREAD = {"desire": (4.0, 3.0), "belief": (1.0 / 3.0, 0.5), "world": (1.0 / 6.0, 0.5)}
"""(centre, spread) of each quantity's model prediction (levels 1..7; probabilities)."""


@dataclass
class Ratings:
    """The observed ratings of one experiment, flattened to one entry per answered rating.

    :param experiment: 1 or 2.
    :param subjects: the subject labels kept (n of them).
    :param scenarios: the scenario numbers kept (people's numbering), S of them.
    :param quantities: the quantities rated, in the predictor's order.
    :param n_options: quantity -> number of options.
    :param subject: (N,) long, index into ``subjects``.
    :param scenario: (N,) long, index into ``scenarios``.
    :param column: (N,) long, the prediction column (quantity, scenario, option), as
        :attr:`.table.BetaTable.columns` orders them.
    :param quantity: (N,) long, index into ``quantities``.
    :param y: (N,) long, the rating as a category 0..L-1 (rating - lowest).
    :param excluded: ``{"subjects": [...], "scenarios": [...], "reasons": {...}}``.
    """

    experiment: int
    subjects: tuple
    scenarios: tuple
    quantities: tuple
    n_options: dict
    subject: torch.Tensor
    scenario: torch.Tensor
    column: torch.Tensor
    quantity: torch.Tensor
    y: torch.Tensor
    excluded: dict = field(default_factory=dict)

    @property
    def n_levels(self) -> int:
        """L, the number of rating levels."""
        lo, hi = SCALES[self.experiment]
        return hi - lo + 1

    @property
    def n(self) -> int:
        return int(self.y.numel())

    @property
    def unit(self) -> torch.Tensor:
        """(N,) the (subject, scenario) unit of each rating: subject * S + scenario."""
        return self.subject * len(self.scenarios) + self.scenario

    def centre_spread(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(C,) centre and spread of every prediction column."""
        centre, spread = [], []
        for q in self.quantities:
            c, s = CENTRE_SPREAD[q]
            width = len(self.scenarios) * self.n_options[q]
            centre += [c] * width
            spread += [s] * width
        return torch.tensor(centre, dtype=torch.float64), torch.tensor(spread, dtype=torch.float64)

    def subset(self, keep: torch.Tensor) -> "Ratings":
        """The ratings where ``keep`` (N,) bool holds (same subjects, scenarios and columns)."""
        pick = lambda t: t[keep]
        return Ratings(self.experiment, self.subjects, self.scenarios, self.quantities, self.n_options,
                       pick(self.subject), pick(self.scenario), pick(self.column), pick(self.quantity),
                       pick(self.y), self.excluded)

    def select_subjects(self, indices) -> "Ratings":
        """The ratings of the subjects at ``indices`` only, re-indexed 0..len(indices)-1."""
        indices = torch.as_tensor(np.asarray(indices), dtype=torch.long)
        new = torch.full((len(self.subjects),), -1, dtype=torch.long)
        new[indices] = torch.arange(len(indices))
        keep = new[self.subject] >= 0
        out = self.subset(keep)
        out.subject = new[out.subject]
        out.subjects = tuple(self.subjects[int(i)] for i in indices)
        return out

    def means(self, subjects=None) -> dict:
        """People's mean rating per quantity, (S, O) arrays (NaN where nobody answered), over
        ``subjects`` (indices; default all)."""
        keep = torch.ones(self.n, dtype=torch.bool) if subjects is None else torch.isin(
            self.subject, torch.as_tensor(subjects))
        lo = SCALES[self.experiment][0]
        total = torch.zeros(self.n_columns, dtype=torch.float64).index_add_(0, self.column[keep],
                                                                            (self.y[keep] + lo).double())
        count = torch.zeros(self.n_columns, dtype=torch.float64).index_add_(
            0, self.column[keep], torch.ones(int(keep.sum()), dtype=torch.float64))
        flat = (total / count).numpy()
        return self.split(flat)

    @property
    def n_columns(self) -> int:
        return sum(len(self.scenarios) * self.n_options[q] for q in self.quantities)

    def split(self, flat) -> dict:
        """(C,) or (..., C) columns as quantity -> (..., S, O)."""
        out, start = {}, 0
        flat = np.asarray(flat)
        for q in self.quantities:
            width = len(self.scenarios) * self.n_options[q]
            out[q] = flat[..., start:start + width].reshape(flat.shape[:-1] + (len(self.scenarios),
                                                                            self.n_options[q]))
            start += width
        return out

    @staticmethod
    def from_people(people: People, known_scenarios, quantities: tuple) -> "Ratings":
        """Check and flatten ``people``'s ratings (module docstring).

        :param known_scenarios: the scenario numbers the experiment has.
        :param quantities: the quantities to use, in the predictor's order.
        :raises ValueError: (one line) a rating off the scale or not whole, a scenario the
            experiment does not have, a missing quantity, or no subject with ratings left.
        """
        experiment = people.experiment
        lo, hi = SCALES[experiment]
        known = set(int(s) for s in known_scenarios)
        unknown = [s for s in people.scenarios if s not in known]
        if unknown:
            raise ValueError(f"scenario {unknown[0]} is not one of Experiment {experiment}'s scenarios "
                             f"({min(known)}..{max(known)})")
        missing = [q for q in quantities if q not in people.ratings]
        if missing:
            raise ValueError(f"no {missing[0]!r} ratings: a fit of Experiment {experiment} needs "
                             f"{', '.join(quantities)}")
        _check_scale(people, quantities, lo, hi)
        dropped_scenarios = [s for s in people.scenarios if experiment == 1 and s in ANALYSED_EXCLUDED]
        scen_keep = [j for j, s in enumerate(people.scenarios) if s not in dropped_scenarios]
        if not scen_keep:
            raise ValueError("no scenario left to fit (the authors left scenarios "
                             f"{', '.join(map(str, ANALYSED_EXCLUDED))} out of their analysis)")
        answered = np.zeros(len(people.subjects), dtype=bool)
        for q in quantities:
            answered |= ~np.isnan(people.ratings[q][:, scen_keep]).all(axis=(1, 2))
        subj_keep = np.nonzero(answered)[0]
        if len(subj_keep) == 0:
            raise ValueError("no subject has any rating to fit")
        return _flatten(people, quantities, scen_keep, subj_keep, lo, dropped_scenarios)


def _check_scale(people: People, quantities, lo: int, hi: int) -> None:
    for q in quantities:
        r = people.ratings[q]
        bad = ~np.isnan(r) & ((r < lo) | (r > hi) | (np.round(r) != r))
        if bad.any():
            i, j, k = (int(v[0]) for v in np.nonzero(bad))
            raise ValueError(f"subject {people.subjects[i]}, scenario {people.scenarios[j]}, "
                             f"{q} option {k + 1}: "
                             f"rating {r[i, j, k]:g} is not a whole number from {lo} to {hi} (Experiment "
                             f"{people.experiment}'s scale)")


def _flatten(people: People, quantities, scen_keep, subj_keep, lo: int, dropped_scenarios) -> Ratings:
    subject, scenario, column, quantity, y = [], [], [], [], []
    n_options = {q: people.ratings[q].shape[2] for q in quantities}
    start = 0
    S = len(scen_keep)
    for qi, q in enumerate(quantities):
        r = people.ratings[q][np.ix_(subj_keep, scen_keep)]                      # (n, S, O)
        i, j, k = np.nonzero(~np.isnan(r))
        subject.append(i)
        scenario.append(j)
        column.append(start + j * n_options[q] + k)
        quantity.append(np.full(len(i), qi))
        y.append(r[i, j, k] - lo)
        start += S * n_options[q]
    cat = lambda parts: torch.as_tensor(np.concatenate(parts), dtype=torch.long)
    dropped_subjects = [people.subjects[i] for i in range(len(people.subjects)) if i not in set(subj_keep)]
    reasons = {}
    if dropped_subjects:
        reasons["subjects"] = "no ratings"
    if dropped_scenarios:
        reasons["scenarios"] = "left out of the authors' analysis (the agent's path is not rational)"
    return Ratings(experiment=people.experiment, subjects=tuple(people.subjects[i] for i in subj_keep),
                   scenarios=tuple(people.scenarios[j] for j in scen_keep), quantities=tuple(quantities),
                   n_options=n_options, subject=cat(subject), scenario=cat(scenario), column=cat(column),
                   quantity=cat(quantity), y=cat(y),
                   excluded={"subjects": dropped_subjects, "scenarios": dropped_scenarios,
                             "reasons": reasons})
