"""torch's Adam over one flat buffer per network: the same arithmetic in 6 kernel calls instead of 6 per tensor.

A 3 x 256 MLP has 8 parameter tensors; torch's single-tensor Adam (the CPU
default) runs its six element-wise operations on each of them, and on one
core the per-call overhead is most of the optimiser's cost (~0.5 ms a step of
a DDPG network here). ``FlatAdam`` makes every parameter, its gradient and its
two moment estimates views into four flat tensors, then runs the same six
operations once over each. The operations are element-wise, so every element
sees the same float32 operations as under ``torch.optim.Adam`` (foreach off):
parameters, moments and steps are bit-for-bit equal
(``tests/test_exactness.py::test_flat_adam_equals_torch_adam``).

Its one difference in behaviour: a parameter that received no gradient in a
step is stepped as if its gradient were zero (torch skips it). Every DDPG
update gives every actor and critic parameter a gradient, which is where it
is used (``CompanionDDPG``); elsewhere, use torch's Adam.

One difference in speed, none in bits: the square root of the second moment.
torch's ``sqrt`` on this CPU costs about 6.3x more on zeros and 39x more on
subnormal values than on normal ones (250,000 float32: 0.128 ms normal, 0.801 ms
zeros, 5.017 ms subnormal; numpy's sqrt has no such gap; flushing subnormals in
the CPU's float modes does not remove it). Late in a run most of the critic's
second moments are exactly that: units whose gradient is zero (dead ReLUs)
decay theirs below float32's smallest normal number, 2**-126 (after epoch 48
of a Dy-Circling DDPG+HER run, 58% of the actor's and critic's second moments
were subnormal and 2% zero), and the step's sqrt
became most of the late epochs' growth (benchmarks/README.md, "A run at its
floor"). So the moment is raised to 2**-126 before its root is taken
(``floor_sqrt``), which gives the same denominator, bit for bit:

- for v in [0, 2**-126], sqrt(v) <= 2**-63 (exactly, sqrt is correctly
  rounded and monotone), so sqrt(v) / c2 <= fl(2**-63 / c2), and for v =
  2**-126 it is that bound;
- while fl(2**-63 / c2) is under half an ulp of eps (checked every step,
  ``_floor_is_exact``; with eps = 1e-8, whose half ulp is 4.4e-16, that holds
  for c2 = sqrt(1 - beta2**t) > 2.5e-4, and with beta2 = 0.999, c2 >= 0.0316 from the first step),
  every such value + eps rounds to eps: the denominator is eps exactly either way;
- every v above 2**-126 is left as it is, and the moments themselves are
  never changed.

``tests/test_exactness.py`` holds FlatAdam against torch's Adam with zero and
subnormal moments; where the bound fails the plain root is taken.
"""

from __future__ import annotations

import numpy as np
import torch as th


class FlatAdam(th.optim.Adam):
    """``torch.optim.Adam`` (one parameter group, no weight decay or amsgrad) on flat buffers."""

    floor_sqrt = True  # raise second moments below the smallest normal float before the root (module docstring)

    def __init__(self, params, lr: float = 1e-3, betas=(0.9, 0.999), eps: float = 1e-8):
        params = list(params)
        super().__init__(params, lr=lr, betas=betas, eps=eps, foreach=False)
        if not params or len({(p.dtype, p.device) for p in params}) != 1:
            raise ValueError("FlatAdam needs parameters, all on one device with one dtype")
        self._params = params
        self._sizes = [p.numel() for p in params]
        self._flat = th.cat([p.detach().reshape(-1) for p in params])
        self._grad = th.zeros_like(self._flat)
        self._exp_avg = th.zeros_like(self._flat)
        self._exp_avg_sq = th.zeros_like(self._flat)
        self._denom = th.empty_like(self._flat)
        self._tiny = th.finfo(self._flat.dtype).tiny
        self._largest_floored_root = np.sqrt(self._tiny) * (1 + 1e-3)  # with a margin for the division's rounding
        self._numpy_dtype = th.empty(0, dtype=self._flat.dtype).numpy().dtype
        self._flat_views, self._grad_views = self._views(self._flat), self._views(self._grad)
        self._step = th.tensor(0.0)  # torch keeps one per parameter; here they are one tensor, all equal
        for p, flat, grad, exp_avg, exp_avg_sq in zip(params, self._flat_views, self._grad_views,
                                                      self._views(self._exp_avg), self._views(self._exp_avg_sq)):
            p.data = flat
            p.grad = grad
            self.state[p] = {"step": self._step, "exp_avg": exp_avg, "exp_avg_sq": exp_avg_sq}

    def _views(self, flat: th.Tensor) -> list[th.Tensor]:
        return [part.view_as(p) for part, p in zip(th.split(flat, self._sizes), self._params)]

    def _relink(self) -> None:
        """Put back any tensor that was replaced by a copy (a reassigned parameter or grad)."""
        for p, flat, grad in zip(self._params, self._flat_views, self._grad_views):
            if p.data_ptr() != flat.data_ptr():
                flat.copy_(p.detach())
                p.data = flat
            current = p.grad
            if current is None:
                grad.zero_()
                p.grad = grad
            elif current.data_ptr() != grad.data_ptr():
                grad.copy_(current)
                p.grad = grad

    def zero_grad(self, set_to_none: bool = True) -> None:
        """Zero the flat gradient in place (``set_to_none`` is ignored: the grads stay views)."""
        self._relink()
        self._grad.zero_()

    @th.no_grad()
    def step(self, closure=None):
        loss = None
        if closure is not None:
            with th.enable_grad():
                loss = closure()
        self._relink()
        group = self.param_groups[0]
        beta1, beta2 = group["betas"]
        lr, eps = group["lr"], group["eps"]
        self._step += 1
        # torch.optim.adam._single_tensor_adam, capturable=False, on the whole buffer
        self._exp_avg.lerp_(self._grad, 1 - beta1)
        self._exp_avg_sq.mul_(beta2).addcmul_(self._grad, self._grad, value=1 - beta2)
        step = self._step.item()
        bias_correction1 = 1 - beta1**step
        bias_correction2 = 1 - beta2**step
        step_size = lr / bias_correction1
        bias_correction2_sqrt = bias_correction2**0.5
        if self.floor_sqrt and self._floor_is_exact(bias_correction2_sqrt, eps):
            root = th.clamp_min(self._exp_avg_sq, self._tiny, out=self._denom).sqrt_()
        else:
            root = self._exp_avg_sq.sqrt()
        denom = root.div_(bias_correction2_sqrt).add_(eps)
        self._flat.addcdiv_(self._exp_avg, denom, value=-step_size)
        return loss

    def _floor_is_exact(self, bias_correction2_sqrt: float, eps: float) -> bool:
        """Whether every second moment at or below the smallest normal float gives the denominator eps exactly:
        sqrt(tiny) / c2, with a margin for the division's rounding, under half the gap from eps to the next float."""
        largest = self._largest_floored_root / bias_correction2_sqrt
        return bool(largest < np.spacing(np.array(eps, dtype=self._numpy_dtype)) / 2)

    def state_dict(self) -> dict:
        """torch's layout: a step tensor of its own per parameter (here one tensor is shared)."""
        state_dict = super().state_dict()
        state_dict["state"] = {k: dict(v, step=v["step"].clone()) for k, v in state_dict["state"].items()}
        return state_dict

    def load_state_dict(self, state_dict: dict) -> None:
        """torch's load, then the loaded moments and step copied into the flat buffers (the views kept)."""
        super().load_state_dict(state_dict)
        loaded = [self.state[p] for p in self._params]
        steps = {float(state["step"]) for state in loaded if "step" in state}
        if len(steps) > 1:
            raise ValueError(f"FlatAdam keeps one step count for all parameters; the state has {sorted(steps)}")
        self._step.fill_(steps.pop() if steps else 0.0)
        for p, state, exp_avg, exp_avg_sq in zip(self._params, loaded, self._views(self._exp_avg),
                                                 self._views(self._exp_avg_sq)):
            if "exp_avg" in state:
                exp_avg.copy_(state["exp_avg"])
                exp_avg_sq.copy_(state["exp_avg_sq"])
            else:  # a parameter torch's Adam never stepped
                exp_avg.zero_()
                exp_avg_sq.zero_()
            self.state[p] = {"step": self._step, "exp_avg": exp_avg, "exp_avg_sq": exp_avg_sq}
        self._relink()
