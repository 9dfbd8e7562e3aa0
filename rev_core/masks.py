"""Binary inpainting masks of the trajectory-steering strategy (paper appendix B).

Masks are per action component (1 = known, replaced during denoising), 0-based:

    paper (1-based)                         here (0-based)
    M_GDH[j] = 1 for j <= i                 gdh_mask(i): anchors 0..i known, all 8 dims
    M_LDH[j] = 1 for j = 1 or j = N2        ldh_mask(): fine 0 and N2-1 known, all 8 dims
    M'_GDH = M_GDH plus entry k             gdh_referring_mask(i, k): + anchor k, x y z only

Paper step i executes anchors 1..i; here anchor 0 is the pose at reset, so our step i
(history anchors 0..i) is the paper's step i + 1, and our slot k is the paper's k + 1.
The rotation and gripper of anchor k stay free (a *partial* constraint).
"""
import numpy as np

from rev_core.actions import ACTION_DIM, TRANS


def gdh_mask(i: int, n1: int) -> np.ndarray:
    """M_GDH at step i: (N1, 8) with rows 0..i set.

    Args:
        i: index of the last executed anchor, 0 <= i <= N1 - 1.
        n1: number of anchors.

    Returns:
        (N1, 8) float mask.
    """
    if not 0 <= i < n1:
        raise IndexError(f'history index {i} outside 0..{n1 - 1}')
    m = np.zeros((n1, ACTION_DIM))
    m[: i + 1] = 1.0
    return m


def ldh_mask(n2: int) -> np.ndarray:
    """M_LDH: (N2, 8) with the first and last rows set."""
    m = np.zeros((n2, ACTION_DIM))
    m[0] = m[-1] = 1.0
    return m


def gdh_referring_mask(i: int, k: int, n1: int) -> np.ndarray:
    """M'_GDH at step i with the referring action at anchor k: (N1, 8).

    Args:
        i: last executed anchor.
        k: temporal position of the referring action, i < k <= N1 - 1.
        n1: number of anchors.

    Returns:
        (N1, 8) mask = gdh_mask(i) plus the translation of anchor k.
    """
    if not i < k < n1:
        raise IndexError(f'referring slot {k} must satisfy {i} < k <= {n1 - 1}')
    m = gdh_mask(i, n1)
    m[k, TRANS] = 1.0
    return m
