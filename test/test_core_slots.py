"""T-P slots: buffer construction, temporal-position embeddings, masking of history slots."""
import pytest
import torch

from rev_core.config import SlotTransformerConfig
from rev_core.slot_transformer import SlotTransformer, build_slots, future_slot_mask, slot_pe_index

N1 = 10


@pytest.mark.parametrize('i', [0, 1, 4, 8])
def test_slots_history_then_copies_of_last(i):
    hist = torch.arange(N1 * 8, dtype=torch.float32).view(1, N1, 8)
    slots = build_slots(hist, torch.tensor([i]))[0]
    assert torch.equal(slots[: i + 1], hist[0, : i + 1])
    for j in range(i + 1, N1):
        assert torch.equal(slots[j], hist[0, i])


@pytest.mark.parametrize('i', [0, 3, 7])
def test_pe_index_shared_for_history_increasing_after(i):
    pe = slot_pe_index(torch.tensor([i]), N1)[0].tolist()
    assert pe[: i + 1] == [0] * (i + 1)
    assert pe[i + 1:] == list(range(1, N1 - i))
    assert future_slot_mask(torch.tensor([i]), N1)[0].tolist() == [j > i for j in range(N1)]


@pytest.mark.parametrize('kind', ['sinusoidal', 'learned'])
def test_embeddings_and_logit_masking(kind):
    torch.manual_seed(0)
    tpp = SlotTransformer(SlotTransformerConfig(width=32, layers=1, heads=4, slot_pe=kind), N1, 16)
    split = torch.tensor([0, 3, 8])
    emb = tpp.pe(slot_pe_index(split, N1))  # (3, N1, 32)
    assert torch.equal(emb[1, 0], emb[1, 3])  # history slots share PE_1
    assert not torch.equal(emb[1, 3], emb[1, 4])  # first padded slot differs
    assert torch.equal(emb[1, 4], emb[0, 1])  # PE depends on distance j - i only
    logits = tpp(torch.randn(3, N1, 8), split, torch.randn(3, 3), torch.randn(3, 16))
    assert logits.shape == (3, N1)
    for b, i in enumerate(split.tolist()):
        assert torch.all(torch.isinf(logits[b, : i + 1])) and torch.all(torch.isfinite(logits[b, i + 1:]))
    k = tpp.predict(torch.randn(3, N1, 8), split, torch.randn(3, 3), torch.randn(3, 16))
    assert torch.all(k > split)
