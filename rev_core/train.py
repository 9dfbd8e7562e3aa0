"""Training entry point: `train(demos, cfg, out_dir)`.

AdamW (betas, eps, weight decay from `TrainConfig`), linear warm-up over `warmup_steps`
then cosine decay to zero, global-norm gradient clipping, EMA of the weights for inference,
loss lines appended to `<out_dir>/train_log.jsonl`, checkpoints every `checkpoint_every`
steps and at the end (see `rev_core.checkpoint`). `resume=True` continues from the step,
weights, EMA and optimiser state saved in out_dir.

Learning rate: the paper uses 1e-4 for GPU runs of hundreds of epochs; for minutes-scale
training on 2 CPU cores the default is 1e-3 (with 500 warm-up steps and gradient clipping),
which reached a lower loss within the same wall time in our measurements.

Threads: `num_threads` defaults to 1. On the shared 2-core box one thread ran a training
step 3-4x faster than two (the ops are small, so thread hand-offs dominate).
"""
from __future__ import annotations

import copy
import json
import math
import shutil
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rev_core import checkpoint as ck
from rev_core.config import RevConfig
from rev_core.dataset import Demonstration, TrainingSet
from rev_core.model import LOSS_TOTAL, RevModel

LOG_FILE = 'train_log.jsonl'
EVAL_LOG_FILE = 'eval_log.jsonl'  # one line per --eval-every evaluation
EVAL_DIR, BEST_DIR = 'eval_candidate', 'best'


def lr_factor(step: int, warmup: int, total: int) -> float:
    """Multiplier of the peak lr: linear warm-up, then cosine to 0 at `total`."""
    if step < warmup:
        return (step + 1) / warmup
    progress = min(1.0, (step - warmup) / max(1, total - warmup))
    return 0.5 * (1.0 + math.cos(math.pi * progress))


class Ema:
    """Exponential moving average of a model's parameters and buffers.

    decay_t = min(max_decay, (1 + t) / (10 + t)) so early averages follow the model.

    Args:
        model: the model being trained.
        max_decay: upper bound of the decay.
    """

    def __init__(self, model: torch.nn.Module, max_decay: float):
        self.model = copy.deepcopy(model).eval().requires_grad_(False)
        self.max_decay, self.step = max_decay, 0

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        d = min(self.max_decay, (1 + self.step) / (10 + self.step))
        for e, p in zip(self.model.state_dict().values(), model.state_dict().values()):
            if e.dtype.is_floating_point:
                e.mul_(d).add_(p.detach(), alpha=1 - d)
            else:
                e.copy_(p)
        self.step += 1


def seed_everything(seed: int) -> np.random.Generator:
    """Seed torch and return a numpy generator."""
    torch.manual_seed(seed)
    return np.random.default_rng(seed)


def make_optimizer(model: torch.nn.Module, cfg: RevConfig) -> torch.optim.AdamW:
    tc = cfg.train
    betas = tc.betas[0], tc.betas[1]  # validated: two floats
    try:  # the fused CPU kernel is ~1.5x faster for these many small tensors
        return torch.optim.AdamW(model.parameters(), lr=tc.lr, betas=betas, eps=tc.eps,
                                 weight_decay=tc.weight_decay, fused=True)
    except (RuntimeError, TypeError):
        return torch.optim.AdamW(model.parameters(), lr=tc.lr, betas=betas, eps=tc.eps, weight_decay=tc.weight_decay)


def _resume(out: Path, model, ema: Ema, optimizer) -> int:
    ck.load_into(model, out / ck.MODEL_FILE)
    ck.load_into(ema.model, out / ck.EMA_FILE)
    state = ck.load_optimizer(out, optimizer)
    ema.step = int(state.get('ema_step', state['step']))
    return int(state['step'])


def _save(out: Path, cfg, data: TrainingSet, model, ema: Ema, optimizer, step: int) -> None:
    ck.save_checkpoint(out, cfg, data.normalizer, model, ema.model)
    ck.save_optimizer(out, optimizer, {'step': step, 'ema_step': ema.step})


def _evaluate(out: Path, cfg, data, model, ema: Ema, evaluate, step: int, evals: list, bar) -> dict:
    """Evaluate the EMA weights at `step`; copy them to out/best when they beat every earlier one."""
    candidate = out / EVAL_DIR
    ck.save_checkpoint(candidate, cfg, data.normalizer, model, ema.model)
    _copy_method_file(out, candidate)
    t = time.perf_counter()
    rate = float(evaluate(candidate))
    record = {'step': step, 'success_rate': rate, 'eval_s': time.perf_counter() - t}
    if all(rate > e['success_rate'] for e in evals):
        shutil.rmtree(out / BEST_DIR, ignore_errors=True)
        candidate.rename(out / BEST_DIR)
        record['best'] = True
    else:
        shutil.rmtree(candidate, ignore_errors=True)
    with open(out / EVAL_LOG_FILE, 'a') as f:
        f.write(json.dumps(record) + '\n')
    bar.write(f'eval at step {step}: success {100 * rate:.0f}%{" (best so far)" if record.get("best") else ""}')
    return record


def _copy_method_file(out: Path, candidate: Path) -> None:
    """A dp_concat run's method.json goes with every candidate, so the evaluation (and best/)
    loads it as the method it is."""
    from rev_core.dp_model import METHOD_FILE
    if (out / METHOD_FILE).is_file():
        shutil.copy2(out / METHOD_FILE, candidate / METHOD_FILE)


def _log(out: Path, record: dict) -> None:
    with open(out / LOG_FILE, 'a') as f:
        f.write(json.dumps(record) + '\n')


def _method_parts(method: str, demos, cfg: RevConfig, normalizer):
    """(training set, model) of `method`: 'rev' or 'dp_concat' (rev_core.dp_model)."""
    if method == 'rev':
        return TrainingSet(demos, cfg, normalizer), RevModel(cfg)
    if method == 'dp_concat':
        from rev_core.dp_model import DpModel, DpTrainingSet
        return DpTrainingSet(demos, cfg, normalizer), DpModel(cfg)
    raise ValueError(f"unknown training method {method!r}; expected 'rev' or 'dp_concat'")


def train(demos: list[Demonstration], cfg: RevConfig, out_dir, resume: bool = False,
          progress: bool = True, log_every: int | None = None, method: str = 'rev',
          evaluate=None, eval_every: int = 0, stop_after: int | None = None) -> dict:
    """Train a ReV model and write its checkpoint.

    Args:
        demos: training demonstrations.
        cfg: configuration (cfg.train holds the optimisation settings).
        out_dir: checkpoint directory (created).
        resume: continue from the checkpoint in out_dir.
        progress: show a tqdm bar.
        log_every: overrides cfg.train.log_every.
        method: 'rev' (RevModel) or 'dp_concat' (the DP baseline; its checkpoint also holds
            method.json).
        evaluate: callable(checkpoint_dir) -> success rate in 0..1, run on the EMA weights
            every `eval_every` steps and at the end; the best one so far is kept in
            `<out_dir>/best/` (selection by success rate, not loss; ties keep the earlier).
        eval_every: steps between evaluations (0 = never).
        stop_after: end the run once step `stop_after` (< cfg.train.steps) is trained, saved and
            evaluated, as if it were stopped there; `resume=True` continues it later (the
            learning-rate schedule still spans cfg.train.steps). None runs to the end.

    Returns:
        summary dict: steps, first/last logged losses, samples_per_s, wall_s, out_dir.
    """
    tc, out = cfg.train, Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(tc.num_threads)
    rng = seed_everything(tc.seed)
    normalizer = ck.load_normalizer(out) if resume else None
    data, model = _method_parts(method, demos, cfg, normalizer)
    model.train()
    if method == 'dp_concat':
        from rev_core.dp_model import METHOD_FILE, method_info
        ck.save_json(out / METHOD_FILE, method_info(cfg))
    ema = Ema(model, tc.ema_decay)
    optimizer = make_optimizer(model, cfg)
    start = _resume(out, model, ema, optimizer) if resume else 0
    if resume:
        rng = seed_everything(tc.seed + start)
    every = log_every or tc.log_every
    history: list[dict] = []
    evals: list[dict] = []
    t0 = time.perf_counter()
    bar = tqdm(range(start, tc.steps), disable=not progress, desc='train', initial=start, total=tc.steps)
    for step in bar:
        for g in optimizer.param_groups:
            g['lr'] = tc.lr * lr_factor(step, tc.warmup_steps, tc.steps)
        losses = model.compute_loss(data.sample_batch(rng, tc.batch_size))
        optimizer.zero_grad(set_to_none=True)
        losses[LOSS_TOTAL].backward()
        if tc.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(model.parameters(), tc.grad_clip)
        optimizer.step()
        ema.update(model)
        if step % every == 0 or step == tc.steps - 1:
            record = {'step': step, 'lr': optimizer.param_groups[0]['lr'],
                      **{k: float(v.detach()) for k, v in losses.items()}}
            history.append(record)
            _log(out, record)
            bar.set_postfix(loss=f'{record[LOSS_TOTAL]:.4f}')
        if (step + 1) % tc.checkpoint_every == 0 and step + 1 < tc.steps:
            _save(out, cfg, data, model, ema, optimizer, step + 1)
        if evaluate is not None and eval_every > 0 and (step + 1) % eval_every == 0 and step + 1 < tc.steps:
            evals.append(_evaluate(out, cfg, data, model, ema, evaluate, step + 1, evals, bar))
        if stop_after is not None and step + 1 == stop_after < tc.steps:
            if (step + 1) % tc.checkpoint_every:
                _save(out, cfg, data, model, ema, optimizer, step + 1)
            bar.close()
            return _summary(tc, start, step + 1, history, evals, t0, out)
    _save(out, cfg, data, model, ema, optimizer, tc.steps)
    if evaluate is not None and eval_every > 0:
        evals.append(_evaluate(out, cfg, data, model, ema, evaluate, tc.steps, evals, bar))
    return _summary(tc, start, tc.steps, history, evals, t0, out)


def _summary(tc, start: int, end: int, history: list, evals: list, t0: float, out: Path) -> dict:
    """What `train` returns: steps, trained_steps, first/last logged losses, throughput, evaluations."""
    wall = time.perf_counter() - t0
    done = end - start
    return {'steps': tc.steps, 'trained_steps': done, 'stopped_at': end if end < tc.steps else None,
            'first': history[0] if history else None,
            'last': history[-1] if history else None, 'wall_s': wall,
            'samples_per_s': done * tc.batch_size / wall if wall > 0 else 0.0, 'out_dir': str(out),
            'evaluations': evals, 'best': max(evals, key=lambda e: e['success_rate'], default=None)}
