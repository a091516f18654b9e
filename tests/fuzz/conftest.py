"""Hypothesis profiles of the fuzz suite.

- ``ci`` (the default): few examples per property, so the whole suite (every command's options,
  every file format) runs in about three minutes on a 2-core machine; derandomized, so a CI run is
  reproducible (the same examples every time) and its failures are the same on a laptop; no
  shrinking (a valid run costs seconds, and shrinking a failure takes tens of runs): a failure is
  reported as found, with its ``@reproduce_failure`` blob.
- ``long`` (``PPL_IGE_FUZZ=long``): many more examples, random seeds, shrinking, for a night's run.
- ``PPL_IGE_FUZZ_EXAMPLES=N`` sets the examples a property of either (``benchmarks/bench_bad_input.py``).

No deadline: a valid run plans with iLQG (seconds); the time bound the properties check is the
harness's, derived from the input's size (``tests/fuzz/harness.py``).
"""

import os

from hypothesis import HealthCheck, Phase, settings

_COMMON = dict(
    deadline=None,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.function_scoped_fixture,
        HealthCheck.data_too_large,
    ],
    print_blob=True,
)

_NO_SHRINK = [Phase.explicit, Phase.reuse, Phase.generate]
settings.register_profile("ci", max_examples=8, derandomize=True, database=None, phases=_NO_SHRINK, **_COMMON)
settings.register_profile("long", max_examples=400, **_COMMON)
settings.load_profile(os.environ.get("PPL_IGE_FUZZ", "ci"))
if os.environ.get("PPL_IGE_FUZZ_EXAMPLES"):  # benchmarks/bench_bad_input.py --examples N
    settings.register_profile("examples", settings.get_profile(os.environ.get("PPL_IGE_FUZZ", "ci")),
                              max_examples=int(os.environ["PPL_IGE_FUZZ_EXAMPLES"]))
    settings.load_profile("examples")
