"""`train(..., evaluate, eval_every)`: the checkpoint with the best success rate (not the lowest
loss) is kept in best/, and every evaluation is logged."""
import json

import numpy as np

from rev_core import checkpoint as ck
from rev_core.synthetic import make_demos, tiny_config
from rev_core.train import BEST_DIR, EVAL_DIR, EVAL_LOG_FILE, train


def test_best_checkpoint_is_kept_by_success_rate(tmp_path):
    rates = iter([0.2, 0.6, 0.4])  # step 10, 20, 30 (the final one)
    seen = []

    def evaluate(checkpoint):
        seen.append(ck.load_model(checkpoint, ema=True)[0])  # a loadable EMA checkpoint each time
        return next(rates)

    cfg = tiny_config(n1=6, n2=4, steps=30)
    summary = train(make_demos(3, image_size=32, steps=40), cfg, tmp_path, progress=False,
                    evaluate=evaluate, eval_every=10)
    assert len(seen) == 3
    assert [e['step'] for e in summary['evaluations']] == [10, 20, 30]
    assert summary['best']['step'] == 20 and summary['best']['success_rate'] == 0.6
    log = [json.loads(line) for line in (tmp_path / EVAL_LOG_FILE).read_text().splitlines()]
    assert [r['success_rate'] for r in log] == [0.2, 0.6, 0.4]
    assert [bool(r.get('best')) for r in log] == [True, True, False]
    assert (tmp_path / BEST_DIR / ck.EMA_FILE).is_file() and not (tmp_path / EVAL_DIR).exists()
    best = ck.load_model(tmp_path / BEST_DIR, ema=True)[0].state_dict()
    final = ck.load_model(tmp_path, ema=True)[0].state_dict()
    assert any(not np.allclose(best[k].numpy(), final[k].numpy()) for k in best)  # step 20, not 30


def test_held_out_evaluation_runs_the_trained_method(tmp_path, capsys):
    """`rev train --method dp_concat --eval-every` evaluates the dp_concat policy (not ReV's)."""
    from rev_ros.cli.train import held_out_evaluator
    cfg = tiny_config(n1=20, n2=9, steps=2)  # pick_place's horizon
    train(make_demos(2, image_size=32, steps=40), cfg, tmp_path, progress=False, method='dp_concat')
    rate = held_out_evaluator('pick_place', 1, 'dp_concat')(tmp_path)
    assert 0.0 <= rate <= 1.0 and 'evaluation failed' not in capsys.readouterr().out
    assert held_out_evaluator('pick_place', 1, 'rev')(tmp_path) == 0.0  # the wrong kind is reported, 0%
    assert 'evaluation failed' in capsys.readouterr().out
