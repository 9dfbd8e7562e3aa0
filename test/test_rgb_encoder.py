"""The RGB encoder's optional keypoints from earlier (finer) conv layers."""
import pytest
import torch

from rev_core.config import EncoderConfig
from rev_core.encoder import ObservationEncoder


def _images(b=2, size=32):
    return torch.randint(0, 256, (b, 3, size, size), dtype=torch.uint8)


def test_extra_keypoint_layers_widen_the_fused_input_and_train_the_early_layer():
    plain = ObservationEncoder(EncoderConfig(image_size=32, channels=[8, 16, 32]))
    fine = ObservationEncoder(EncoderConfig(image_size=32, channels=[8, 16, 32], extra_keypoint_layers=[0, 1]))
    assert plain.fuse[0].in_features == 2 * 32 + 64
    assert fine.fuse[0].in_features == 2 * (32 + 8 + 16) + 64
    assert plain.state_dict().keys() <= fine.state_dict().keys()  # old checkpoints keep their layout
    proprio = torch.zeros(2, 8)
    out = fine(_images(), proprio)
    assert out.shape == (2, 128) and torch.all(torch.isfinite(out))
    # cut the path through the later layers: the early layer still gets a gradient via its tap
    for p in list(fine.cnn[3].parameters()):
        p.requires_grad_(False)
    fine(_images(), proprio).sum().backward()
    assert fine.cnn[0].weight.grad is not None and fine.cnn[0].weight.grad.abs().sum() > 0


def test_extra_keypoint_layers_are_checked():
    with pytest.raises(ValueError, match='extra_keypoint_layers'):
        EncoderConfig(channels=[8, 16, 32], extra_keypoint_layers=[2])  # the last layer is always used
