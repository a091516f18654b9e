"""The models held against people's judgments (Baker et al. 2017's measure and more):
:mod:`~ppl_ige.models.btom.people.against` (people's summary, r, the crossed bootstrap),
:mod:`~ppl_ige.models.btom.people.attenuation` (r corrected for the subjects' noise in people's summary),
:mod:`~ppl_ige.models.btom.people.cv` (beta chosen on other subjects),
:mod:`~ppl_ige.models.btom.people.comparison` (every model against people, what ``--compare-people`` runs),
:mod:`~ppl_ige.models.btom.people.synthetic` (simulated people where the true r is known),
:mod:`~ppl_ige.models.btom.people.plots`.

People's judgments themselves (the long CSV format, :class:`ppl_ige.models.btom.data.judgments.People`)
are data: :mod:`ppl_ige.models.btom.data.judgments`. This package was the module of that format; its names
still resolve here for one release, with a ``DeprecationWarning``.
"""

from ppl_ige.deprecation import renamed_exports

_JUDGMENTS = ("People", "OPTION_NAMES", "CSV_COLUMNS", "load_exp1_people", "load_exp2_people",
              "write_people_csv", "read_people_csv", "MAX_JUDGMENT_ROWS")
"""The old module's public names, now :mod:`ppl_ige.models.btom.data.judgments`'s."""


__getattr__ = renamed_exports(__name__, {n: f"ppl_ige.models.btom.data.judgments.{n}" for n in _JUDGMENTS},
                              globals())
