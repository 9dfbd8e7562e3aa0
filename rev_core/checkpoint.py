"""Checkpoints: safetensors weights + JSON config, normaliser and train state; no pickles.

    <dir>/config.json          RevConfig.to_dict()
    <dir>/normalizer.json      Normalizer.to_dict()
    <dir>/model.safetensors    raw weights
    <dir>/ema.safetensors      EMA weights (used by the policy)
    <dir>/optimizer.safetensors  AdamW state tensors (resume only)
    <dir>/train_state.json     step, optimiser hyper-parameters, EMA step (resume only)
"""
from __future__ import annotations

import json
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from rev_core.config import RevConfig
from rev_core.normalizer import Normalizer

CONFIG_FILE = 'config.json'
NORMALIZER_FILE = 'normalizer.json'
MODEL_FILE = 'model.safetensors'
EMA_FILE = 'ema.safetensors'
OPTIMIZER_FILE = 'optimizer.safetensors'
TRAIN_STATE_FILE = 'train_state.json'


class CheckpointError(RuntimeError):
    """A checkpoint file is missing, unreadable or does not match the model."""


def _contiguous(state: dict) -> dict:
    return {k: v.detach().contiguous().clone() for k, v in state.items()}


def save_weights(path: Path, state: dict) -> None:
    """Write a state dict of tensors as safetensors (atomically via a temp file)."""
    tmp = path.with_suffix('.tmp')
    save_file(_contiguous(state), str(tmp))
    tmp.replace(path)


def load_weights(path: Path) -> dict:
    """Read a safetensors file; CheckpointError names the file on failure."""
    if not path.is_file():
        raise CheckpointError(f'missing checkpoint file: {path}')
    try:
        return load_file(str(path))
    except Exception as exc:  # safetensors raises several types
        raise CheckpointError(f'corrupt checkpoint file {path}: {exc}') from exc


def load_into(module: torch.nn.Module, path: Path) -> None:
    """Load weights into a module, strictly; mismatches raise CheckpointError."""
    state = load_weights(path)
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise CheckpointError(f'{path} does not match the model: {exc}') from exc


def save_json(path: Path, data: dict) -> None:
    """Write JSON atomically."""
    tmp = path.with_suffix('.tmp')
    tmp.write_text(json.dumps(data, indent=2))
    tmp.replace(path)


def load_json(path: Path) -> dict:
    """Read JSON; CheckpointError names the file on failure."""
    if not path.is_file():
        raise CheckpointError(f'missing checkpoint file: {path}')
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise CheckpointError(f'corrupt checkpoint file {path}: {exc}') from exc


def save_checkpoint(out_dir, cfg: RevConfig, normalizer: Normalizer, model, ema_model) -> None:
    """Write config, normaliser, model and EMA weights into out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    save_json(out / CONFIG_FILE, cfg.to_dict())
    save_json(out / NORMALIZER_FILE, normalizer.to_dict())
    save_weights(out / MODEL_FILE, model.state_dict())
    save_weights(out / EMA_FILE, ema_model.state_dict())


# Values that fields added after the first checkpoints take when a config.json lacks them,
# so that those checkpoints load and behave exactly as they were trained.
LEGACY_DEFAULTS = {'local_head': {'residual_scale': 0.0}}


def with_legacy_defaults(data: dict) -> dict:
    """Fill fields missing from an older config.json with their pre-field behaviour."""
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    for section, values in LEGACY_DEFAULTS.items():
        for key, value in values.items():
            data.setdefault(section, {}).setdefault(key, value)
    return data


def load_config(ckpt_dir) -> RevConfig:
    """RevConfig of a checkpoint directory (older configs via `with_legacy_defaults`)."""
    path = Path(ckpt_dir) / CONFIG_FILE
    try:
        return RevConfig.from_dict(with_legacy_defaults(load_json(path)))
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f'invalid config in {path}: {exc}') from exc


def load_normalizer(ckpt_dir) -> Normalizer:
    """Normalizer of a checkpoint directory."""
    path = Path(ckpt_dir) / NORMALIZER_FILE
    try:
        return Normalizer.from_dict(load_json(path))
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f'invalid normalizer in {path}: {exc}') from exc


def load_model(ckpt_dir, ema: bool = True):
    """(RevModel in eval mode, RevConfig, Normalizer) from a checkpoint directory."""
    from rev_core.model import RevModel  # local import keeps this module light
    cfg = load_config(ckpt_dir)
    model = RevModel(cfg)
    load_into(model, Path(ckpt_dir) / (EMA_FILE if ema else MODEL_FILE))
    return model.eval(), cfg, load_normalizer(ckpt_dir)


def save_optimizer(out_dir, optimizer: torch.optim.Optimizer, train_state: dict) -> None:
    """AdamW state as safetensors + train_state.json (param groups, step, ...)."""
    sd = optimizer.state_dict()
    tensors = {f'{pid}.{name}': (v if torch.is_tensor(v) else torch.tensor(v))
               for pid, st in sd['state'].items() for name, v in st.items()}
    out = Path(out_dir)
    if tensors:
        save_weights(out / OPTIMIZER_FILE, tensors)
    groups = [{k: v for k, v in g.items()} for g in sd['param_groups']]
    save_json(out / TRAIN_STATE_FILE, dict(train_state, param_groups=groups))


def load_optimizer(ckpt_dir, optimizer: torch.optim.Optimizer) -> dict:
    """Restore optimizer state; returns the train_state dict."""
    ckpt = Path(ckpt_dir)
    state = load_json(ckpt / TRAIN_STATE_FILE)
    tensors = load_weights(ckpt / OPTIMIZER_FILE) if (ckpt / OPTIMIZER_FILE).exists() else {}
    per_param: dict = {}
    for key, v in tensors.items():
        pid, name = key.split('.', 1)
        per_param.setdefault(int(pid), {})[name] = v
    try:
        optimizer.load_state_dict({'state': per_param, 'param_groups': state['param_groups']})
    except (KeyError, ValueError) as exc:
        raise CheckpointError(f'{ckpt / TRAIN_STATE_FILE} does not match the optimizer: {exc}') from exc
    return state
