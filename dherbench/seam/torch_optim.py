"""torch's optimiser set-up without importing ``torch._dynamo`` (see ``dherbench.seam``).

``torch.optim.Optimizer`` wraps ``add_param_group``, ``state_dict``,
``load_state_dict`` and ``zero_grad`` in ``torch._disable_dynamo``, which on
the first call imports ``torch._dynamo`` (the compiler front end: about 1.4
CPU-s, the largest single cost of a training process's start) only to build a
wrapper that keeps the compiler from tracing into them. dherbench never
compiles, so that wrapper is the function itself: ``skip_dynamo_import`` fills
each one's cache (the attribute ``torch._disable_dynamo`` looks up before it
imports anything) with the plain function. Nothing computes differently: with
no compiled code in the process, the wrapper would only have switched off a
frame hook that is already off.

Left as it is where it does not apply: a process that has imported
``torch._dynamo`` already (it may compile), or a torch whose wrappers lack the
cache. torch's own ``Adam.step`` imports the compiler on its first call anyway
(DQN's optimiser); ``FlatAdam``'s step, every DDPG run's, does not.
"""

from __future__ import annotations

import sys

import torch as th

CACHE = "__dynamo_disable"  # torch/_compile.py: the disabled function, cached on the wrapped one
WRAPPED_METHODS = ("add_param_group", "state_dict", "load_state_dict", "zero_grad")


def skip_dynamo_import() -> None:
    """Let ``Optimizer``'s set-up methods run without importing ``torch._dynamo`` (module docstring)."""
    if "torch._dynamo" in sys.modules:
        return
    for name in WRAPPED_METHODS:
        function = getattr(getattr(th.optim.Optimizer, name), "__wrapped__", None)
        if function is not None and not hasattr(function, CACHE):
            setattr(function, CACHE, function)
