"""A Dask worker preload: import what every ppl_ige item needs when the worker starts.

Torch, Pyro and MuJoCo take seconds to import; a worker would otherwise pay that at its first
task, after the run has begun (and the first items of a run would seem slow). The embedded
cluster preloads this module; a worker started by hand can too::

    dask worker tcp://10.1.2.3:8786 --nthreads 1 --preload ppl_ige.parallel.worker_setup
"""

import mujoco  # noqa: F401
import pyro  # noqa: F401
import torch  # noqa: F401

import ppl_ige.goals  # noqa: F401
import ppl_ige.inference  # noqa: F401
