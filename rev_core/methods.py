"""`load_method(checkpoint_dir, method, **kw)`: one factory for ReV and every baseline.

| method     | checkpoint | what steers |
|---|---|---|
| rev        | ReV        | TPP + masked denoising (anchor k inpainted) |
| linear, cubic, min_snap | ReV | as rev, LDH replaced by interpolation |
| none       | ReV        | nothing: the point is withheld from the policy |
| guided     | dp_concat, or ReV (its GDH) | guidance (`rev_core.guidance`), the point withheld |
| dp_concat  | dp_concat  | the point concatenated to the observation |

Every one is a `rev_core.closed_loop.ClosedLoopPolicy` (reset, set_referring_points, step -> Segment, done).
"""
from __future__ import annotations

from pathlib import Path

from rev_core.closed_loop import ClosedLoopPolicy
from rev_core.dp_model import DP_CONCAT, METHOD_FILE

REV, NONE, GUIDED = 'rev', 'none', 'guided'
INTERPOLATED = ('linear', 'cubic', 'min_snap')
METHOD_NAMES = (REV, *INTERPOLATED, NONE, GUIDED, DP_CONCAT)
DEFAULT_GUIDANCE_SCALE = 0.5


def checkpoint_method(ckpt_dir) -> str:
    """'dp_concat' for a checkpoint with method.json, else 'rev'."""
    import json
    path = Path(ckpt_dir) / METHOD_FILE
    return json.loads(path.read_text()).get('method', DP_CONCAT) if path.is_file() else REV


def load_method(ckpt_dir, method: str = REV, **kw) -> ClosedLoopPolicy:
    """A closed-loop policy of `method` from a checkpoint directory.

    Args:
        ckpt_dir: checkpoint directory (ReV or dp_concat; see the table above).
        method: one of METHOD_NAMES.
        **kw: passed on: device / ddim_steps / tpp_every / seed / num_threads (ReV),
            guidance_scale (guided), ddim_steps / seed / num_threads (DP).

    Raises:
        ValueError for an unknown method or a checkpoint of the wrong kind;
        rev_core.checkpoint.CheckpointError for an unusable checkpoint.
    """
    from rev_core.baselines import DpPolicy, GuidedRevPolicy, WithheldPointPolicy
    from rev_core.policy import RevPolicy
    if method not in METHOD_NAMES:
        raise ValueError(f'unknown method {method!r}; choose from {list(METHOD_NAMES)}')
    kind = checkpoint_method(ckpt_dir)
    if method == DP_CONCAT:
        if kind != DP_CONCAT:
            raise ValueError(f'{ckpt_dir} is a ReV checkpoint; dp_concat needs one from `rev train --method dp_concat`')
        kw.pop('tpp_every', None), kw.pop('interpolator', None), kw.pop('guidance_scale', None)
        return DpPolicy.from_checkpoint(ckpt_dir, condition_on_point=True, **kw)
    if method == GUIDED:
        scale = kw.pop('guidance_scale', DEFAULT_GUIDANCE_SCALE)
        if kind == DP_CONCAT:
            kw.pop('tpp_every', None), kw.pop('interpolator', None)
            return DpPolicy.from_checkpoint(ckpt_dir, condition_on_point=False, guidance_scale=scale, **kw)
        return GuidedRevPolicy.from_checkpoint(ckpt_dir, guidance_scale=scale, **kw)
    if kind != REV:
        raise ValueError(f'{ckpt_dir} is a {kind} checkpoint; method {method!r} needs a ReV checkpoint')
    kw.pop('guidance_scale', None)
    if method in INTERPOLATED:
        kw['interpolator'] = method
    policy = RevPolicy.from_checkpoint(ckpt_dir, **kw)
    return WithheldPointPolicy(policy) if method == NONE else policy
