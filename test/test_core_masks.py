"""Inpainting masks M_GDH, M_LDH, M'_GDH (0-based)."""
import numpy as np
import pytest
import torch

from rev_core import masks as M
from rev_core.model import history_mask, segment_mask


@pytest.mark.parametrize('i', [0, 3, 15])
def test_gdh_mask_rows(i):
    m = M.gdh_mask(i, 16)
    assert m.shape == (16, 8)
    assert np.all(m[: i + 1] == 1) and np.all(m[i + 1:] == 0)


def test_ldh_mask_ends_only():
    m = M.ldh_mask(9)
    assert m.shape == (9, 8) and m[0].all() and m[-1].all() and not m[1:-1].any()


def test_referring_mask_fixes_translation_of_k_only():
    m = M.gdh_referring_mask(2, 7, 16)
    np.testing.assert_array_equal(m[7], [1, 1, 1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(np.delete(m, 7, 0), np.delete(M.gdh_mask(2, 16), 7, 0))
    with pytest.raises(IndexError):
        M.gdh_referring_mask(7, 7, 16)


def test_batched_masks_match_single():
    split, slot = torch.tensor([0, 4, 2]), torch.tensor([5, -1, 3])
    hm = history_mask(split, 10, slot).numpy()
    np.testing.assert_array_equal(hm[0], M.gdh_referring_mask(0, 5, 10))
    np.testing.assert_array_equal(hm[1], M.gdh_mask(4, 10))
    np.testing.assert_array_equal(hm[2], M.gdh_referring_mask(2, 3, 10))
    np.testing.assert_array_equal(segment_mask(2, 9).numpy()[1], M.ldh_mask(9))
