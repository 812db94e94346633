"""Flush subnormal floats to zero inside an optimiser's step, and only there (``flush_subnormals``, off).

Why it exists: late in a run, units whose gradient is exactly zero (dead ReLUs)
decay their Adam moments below float32's smallest normal number (2**-126,
about 1.2e-38), and on CPUs whose float units take a slow microcode path on
such values, every operation of the step on them slows down.
``torch.set_flush_denormal(True)`` sets the CPU's flush-to-zero and
denormals-are-zero modes for the calling thread: subnormal inputs read as 0,
subnormal results become 0. Runs train with one torch thread, so every kernel
of the step runs on the thread that set the mode.

What it does on the development machine (AMD EPYC): nothing that matters. Its
float units multiply and add subnormals at full speed; the one slow operation
is torch's ``sqrt``, on zeros and subnormals alike, and the CPU's float modes
do not change that (``FlatAdam.floor_sqrt``, the exact fix, on by default,
does). Measured on a critic-sized ``FlatAdam`` step with 65% subnormal
moments (benchmarks/README.md, "A run at its floor"): 2.10 ms before the
floor, 0.34 ms with it, 0.31 ms with it and this flush, 0.52 ms with the flush
alone. It stays an option for CPUs with slow subnormal arithmetic, unmeasured
here, to be checked there as below before anyone relies on it.

Why the parameters, and so every metric, should come out the same bits (an
argument; the whole committed runs retrained with the setting are the
evidence, benchmarks/README.md):

- A flush changes a value by less than 2**-126 in absolute terms, and Adam's
  moment recursions are contractions (``beta < 1``), so the flushed and
  unflushed moments differ by about 2**-126 at most, in absolute value.
- ``denom = sqrt(v) / c2 + eps``: for v below 2**-126, sqrt(v) / c2 is at most
  about 3.5e-18 (c2 = sqrt(1 - beta2**t) >= 0.0316), under half an ulp of
  eps = 1e-8 (4.4e-16), so denom is eps exactly either way.
- A parameter moves by ``lr * m_hat / denom``; a moment difference of 2**-126
  changes that by at most 1e-3 * 1.2e-38 / 1e-8, about 1e-33: below half an
  ulp of every parameter larger than about 1e-26 in magnitude. The stored bits
  can differ only where an unflushed result lies within such a margin of a
  rounding midpoint, which the margin's size makes vanishingly rare.

Outside the step (forward, backward, MuJoCo, numpy) nothing changes: the mode
is set by a pre-step hook and cleared by a post-step hook. Cleared means off,
torch's default; nothing else in a run sets it.
"""

from __future__ import annotations

import torch as th


def _flush_on(optimizer, args, kwargs) -> None:
    th.set_flush_denormal(True)


def _flush_off(optimizer, args, kwargs) -> None:
    th.set_flush_denormal(False)


def flush_subnormals_in_steps(optimizer: th.optim.Optimizer) -> None:
    """Make every ``optimizer.step()`` run with subnormals flushed to zero, and only the step."""
    optimizer.register_step_pre_hook(_flush_on)
    optimizer.register_step_post_hook(_flush_off)


def count_subnormals(tensor: th.Tensor) -> int:
    """How many entries are subnormal (non-zero and below the dtype's smallest normal magnitude)."""
    magnitude = tensor.detach().abs()
    return int(((magnitude > 0) & (magnitude < th.finfo(tensor.dtype).tiny)).sum())
