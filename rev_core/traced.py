"""TracedCall: a network module run as a TorchScript trace at inference, same numbers, less Python.

A batch-1 policy step is hundreds of small tensor operations; on the development CPU most of a
denoiser call was Python dispatch, not arithmetic. `torch.jit.trace` records the operations of
one call and replays them without the Python layer. The trace replays the same kernels, so its
output equals the module's bit for bit (test_traced.py checks every head of a checkpoint).

A trace is made per input signature (the shapes and dtypes of the arguments), because a trace
may bake shapes in; at most `max_traces` of them, after that (or if tracing fails) the module
runs eagerly. The wrapper is for inference only: it runs under `torch.no_grad()`.
"""
from __future__ import annotations

import warnings

import torch
from torch import nn


def signature(args) -> tuple:
    """The shapes and dtypes of tensor arguments (other values as they are)."""
    return tuple((tuple(a.shape), a.dtype) if isinstance(a, torch.Tensor) else a for a in args)


class TracedCall:
    """Call `module(*args)` through a cached trace per argument signature.

    Args:
        module: an eval-mode nn.Module whose forward takes tensors only.
        enabled: False runs the module eagerly (for comparison and for debugging).
        max_traces: signatures traced at most; later new ones run eagerly.
    """

    def __init__(self, module: nn.Module, enabled: bool = True, max_traces: int = 8):
        self.module = module
        self.enabled = enabled
        self.max_traces = max_traces
        self._traces: dict[tuple, torch.jit.ScriptModule] = {}
        self.failed = False

    def __call__(self, *args: torch.Tensor) -> torch.Tensor:
        if not self.enabled or self.failed or self.module.training:
            return self.module(*args)
        key = signature(args)
        trace = self._traces.get(key)
        if trace is None:
            if len(self._traces) >= self.max_traces:
                return self.module(*args)
            trace = self._trace(key, args)
            if trace is None:
                return self.module(*args)
        with torch.no_grad():
            return trace(*args)

    def _trace(self, key: tuple, args) -> torch.jit.ScriptModule | None:
        """Trace the module on `args` (None, and eager from then on, if that fails)."""
        try:
            with torch.inference_mode(False), torch.no_grad(), warnings.catch_warnings():
                warnings.simplefilter('ignore')  # TracerWarnings of nn.Module internals
                plain = tuple(a.clone() if isinstance(a, torch.Tensor) else a for a in args)
                trace = torch.jit.trace(self.module, plain, check_trace=False)
        except Exception as err:  # an untraceable module still runs, eagerly
            warnings.warn(f'tracing {type(self.module).__name__} failed ({err}); it runs eagerly')
            self.failed = True
            return None
        self._traces[key] = trace
        return trace
