"""Normalizer round trips and hemisphere handling."""
import numpy as np
import torch

from rev_core import actions as A
from rev_core.normalizer import Normalizer


def _actions(rng, m=200):
    a = np.concatenate([rng.uniform([0.1, -0.3, 0.0], [0.5, 0.3, 0.4], (m, 3)),
                        A.normalize_quat(rng.normal([1, 0, 0, 0.05], 0.1, (m, 4))),
                        rng.integers(0, 2, (m, 1))], 1)
    return a


def test_round_trip_numpy_torch_and_json(tmp_path):
    rng = np.random.default_rng(0)
    a = _actions(rng)
    for mode in ('minmax', 'meanstd'):
        n = Normalizer.fit(a, mode)
        z = n.normalize(a)
        np.testing.assert_allclose(n.unnormalize(z), a, atol=1e-12)
        zt = n.normalize(torch.as_tensor(a, dtype=torch.float64))
        np.testing.assert_allclose(zt.numpy(), z, atol=1e-12)
        n.save(tmp_path / 'n.json')
        m = Normalizer.load(tmp_path / 'n.json')
        np.testing.assert_array_equal(m.normalize(a), z)
    n = Normalizer.fit(a, 'minmax')
    z = n.normalize(a)
    assert np.all(np.abs(z[:, :3]) <= 1 + 1e-12)
    np.testing.assert_array_equal(np.unique(z[:, 7]), [-1.0, 1.0])
    np.testing.assert_allclose(n.normalize_point(a[:, :3]), z[:, :3])


def test_constant_dimension_does_not_blow_up():
    a = np.tile([0.3, 0.0, 0.2, 0, 0, 0, 1, 0], (10, 1)).astype(float)
    z = Normalizer.fit(a).normalize(a + 0.001)
    assert np.all(np.abs(z[:, :7]) < 0.1)


def test_hemisphere_reference_for_tool_down():
    q = np.array([[1, 0, 0, 0.01], [-1, 0, 0, 0.01], [0.99, 0.1, 0, -0.01]])
    ref = Normalizer.hemisphere_reference(q)
    flipped = A.to_hemisphere(q, ref)
    assert np.all(flipped @ ref > 0)
    assert np.all(A.to_wire_quat(flipped)[:, 3] >= 0)
