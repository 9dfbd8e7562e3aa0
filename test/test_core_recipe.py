"""Data recipe: 7th-order blend continuity, exact hit, TPP labels; dataset batches."""
import numpy as np

from rev_core import actions as A, recipe
from rev_core.config import RecipeConfig
from rev_core.dataset import TrainingSet, nearest_image
from rev_core.recipe import apply_recipe, blend_point, smoothstep7
from rev_core.synthetic import make_demos, tiny_config
from rev_core.trajectory import anchors_of


def test_smoothstep7_boundary_derivatives():
    p = np.polynomial.Polynomial([0, 0, 0, 0, 35, -84, 70, -20])
    u = np.linspace(0, 1, 11)
    np.testing.assert_allclose(smoothstep7(u), p(u), atol=1e-12)
    assert p(0) == 0 and p(1) == 1
    for d in (1, 2, 3):
        assert abs(p.deriv(d)(0)) < 1e-12 and abs(p.deriv(d)(1)) < 1e-9


def _fd(x, i, d, h, side):
    """d-th one-sided finite difference at index i (side=+1 forward, -1 backward) / h^d."""
    pts = [x[i + side * n] for n in range(d + 1)]
    return np.diff(np.array(pts[::side] if side > 0 else pts[::-1]), n=d, axis=0)[0] / h ** d


def test_blend_continuity_through_jerk_and_exact_hit():
    n, c, w = 20001, 10000, 5000  # fine grid: one-sided differences sit at u ~ 4e-4
    h = 1.0 / (n - 1)
    t = np.linspace(0, 1, n)
    fine = np.zeros((n, 8))
    fine[:, 0], fine[:, 1], fine[:, 2] = np.sin(3 * t), t ** 2, np.cos(2 * t)
    point = np.array([0.9, 0.1, -0.2])
    out = blend_point(fine, c, point, w)
    np.testing.assert_array_equal(out[c, :3], point)  # hit exactly
    np.testing.assert_array_equal(out[: c - w + 1], fine[: c - w + 1])  # untouched outside
    np.testing.assert_array_equal(out[c + w:], fine[c + w:])
    np.testing.assert_array_equal(out[:, 3:], fine[:, 3:])
    # derivative scale of the displacement inside the window, per order
    disp = out[:, :3] - fine[:, :3]
    for d in (1, 2, 3):
        inside = max(np.abs(_fd(disp, j, d, h, 1)).max() for j in range(c - w, c, w // 50))
        for edge, side in ((c - w, 1), (c + w, -1)):
            blended, orig = _fd(out[:, :3], edge, d, h, side), _fd(fine[:, :3], edge, d, h, side)
            assert np.all(np.abs(blended - orig) < 0.01 * inside), (d, edge)


def test_recipe_labels_are_future_anchor_slots():
    rng = np.random.default_rng(0)
    n1, n2 = 12, 6
    cfg = RecipeConfig(perturb_prob=1.0, blend_half_window=8)
    fine = np.tile(np.linspace(0, 1, (n1 - 1) * (n2 - 1) + 1)[:, None], (1, 8)) * 0.3
    seen = set()
    for _ in range(300):
        out, i, k, point = apply_recipe(rng, fine, n1, n2, cfg)
        assert 0 <= i <= n1 - 3 and i < k <= n1 - 2
        np.testing.assert_array_equal(anchors_of(out, n1, n2)[k, :3], point)
        assert np.all(point >= cfg.workspace_min) and np.all(point <= cfg.workspace_max)
        np.testing.assert_array_equal(out[[0, -1]], fine[[0, -1]])
        seen.add(i)
    assert len(seen) > 3
    assert apply_recipe(rng, fine, n1, n2, RecipeConfig(perturb_prob=0.0))[2] is None


def test_training_batch_shapes_and_consistency():
    cfg = tiny_config(n1=8, n2=5)
    demos = make_demos(3, image_size=48, steps=50)
    ds = TrainingSet(demos, cfg)
    b = ds.sample_batch(np.random.default_rng(0), 64)
    assert b[A.OBS_IMAGE].shape == (64, 3, 32, 32) and b[A.OBS_IMAGE].dtype.is_floating_point is False
    assert b[A.ANCHORS].shape == (64, 8, 8) and b[A.SEGMENT].shape == (64, 5, 8)
    has = b[A.HAS_REF]
    assert has.any() and (~has).any()
    assert bool((b[A.REF_SLOT][has] > b[A.SPLIT][has]).all())
    idx = np.arange(64)[has.numpy()]
    np.testing.assert_allclose(b[A.ANCHORS][idx, b[A.REF_SLOT][has], :3].numpy(),
                               b[A.REF_POINT][has].numpy(), atol=1e-6)
    seg_first = b[A.ANCHORS][np.arange(64), b[A.SEG_INDEX]]
    np.testing.assert_allclose(b[A.SEGMENT][:, 0].numpy(), seg_first.numpy(), atol=1e-6)
    np.testing.assert_allclose(b[A.OBS_PROPRIO].numpy(),
                               b[A.ANCHORS][np.arange(64), b[A.SPLIT]].numpy(), atol=1e-6)


def test_nearest_image():
    np.testing.assert_array_equal(nearest_image(np.array([0.0, 1.0, 2.0]), np.array([0.4, 0.6, 5.0])),
                                  [0, 1, 2])


def _grasping_trajectory(n1=20, n2=9):
    """(N, 8) line with the gripper closing at fine step 50 and opening at step 120."""
    n = (n1 - 1) * (n2 - 1) + 1
    fine = np.zeros((n, 8))
    fine[:, 0] = np.linspace(0.2, 0.4, n)
    fine[:, 2] = 0.1
    fine[:, 6] = 1.0  # qw (layout x y z + 3 rotation + gripper does not matter here)
    fine[50:120, A.GRIPPER] = 1.0
    return fine


def test_gripper_guard_keeps_grasp_and_release_unblended():
    n1, n2, guard = 20, 9, 12
    fine = _grasping_trajectory(n1, n2)
    cfg = RecipeConfig(perturb_prob=1.0, gripper_guard_steps=guard)
    rng = np.random.default_rng(0)
    labelled = 0
    for _ in range(400):
        out, i, k, point = apply_recipe(rng, fine, n1, n2, cfg)
        for t in (50, 120):  # the fine steps around each gripper change are the demonstration's
            np.testing.assert_array_equal(out[t - guard:t + guard + 1], fine[t - guard:t + guard + 1])
        if k is not None:
            labelled += 1
            c = k * (n2 - 1)
            assert i < k <= n1 - 2 and np.array_equal(out[c, :3], point)
            assert all(abs(c - t) > cfg.blend_half_window // 2 + guard for t in (50, 120))
    assert labelled > 100  # slots away from the grasp and the release remain


def test_no_guard_is_the_papers_recipe_draw_for_draw():
    fine = _grasping_trajectory()
    a = [apply_recipe(np.random.default_rng(s), fine, 20, 9, RecipeConfig())[2] for s in range(50)]
    b = [apply_recipe(np.random.default_rng(s), fine, 20, 9, RecipeConfig(gripper_guard_steps=0))[2]
         for s in range(50)]
    assert a == b and any(k is not None and abs(k * 8 - 50) <= 16 for k in a)  # it does blend over grasps


def test_passed_point_puts_a_referring_action_in_the_history():
    n1, n2 = 20, 9
    fine = _grasping_trajectory(n1, n2)
    cfg = RecipeConfig(perturb_prob=0.0, passed_point_prob=1.0)
    rng = np.random.default_rng(3)
    moved_in_history = 0
    for _ in range(200):
        out, i, k, point = apply_recipe(rng, fine, n1, n2, cfg)
        assert k is None and point is None  # no future referring action: no TPP label
        moved = np.nonzero(np.abs(out[:, :3] - fine[:, :3]).max(axis=1) > 1e-9)[0]
        if i == 0:
            assert moved.size == 0  # nothing before the first anchor to pass
            continue
        assert moved.size > 0
        peak = int(np.argmax(np.linalg.norm(out[:, :3] - fine[:, :3], axis=1)))
        assert 1 <= peak // (n2 - 1) <= i and peak % (n2 - 1) == 0  # the point is a history anchor
        moved_in_history += 1
    assert moved_in_history > 100


def test_passed_point_off_draws_nothing():
    fine = _grasping_trajectory()
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    assert recipe.passed_point(rng, fine, 4, 9, RecipeConfig()) is fine
    assert rng.bit_generator.state == state  # the paper's recipe samples draw for draw as before


def test_passed_point_keeps_the_future_label():
    n1, n2 = 20, 9
    fine = _grasping_trajectory(n1, n2)
    cfg = RecipeConfig(perturb_prob=1.0, passed_point_prob=1.0)
    rng = np.random.default_rng(7)
    for _ in range(100):
        out, i, k, point = apply_recipe(rng, fine, n1, n2, cfg)
        assert i < k <= n1 - 2 and np.array_equal(out[k * (n2 - 1), :3], point)


def test_referring_slots_keep_the_points_out_of_the_other_anchors():
    from rev_core.config import RecipeConfig
    from rev_core.recipe import apply_recipe
    n1, n2 = 16, 9
    fine = np.zeros(((n1 - 1) * (n2 - 1) + 1, 8))
    fine[:, 0] = np.linspace(0.2, 0.4, len(fine))
    cfg = RecipeConfig(perturb_prob=1.0, referring_slots=[1, 2, 3, 4, 5, 14])
    ks, none = set(), 0
    for seed in range(400):
        out, i, k, point = apply_recipe(np.random.default_rng(seed), fine, n1, n2, cfg)
        if k is None:
            none += 1
            continue
        ks.add(k)
        assert k > i and k in cfg.referring_slots
        np.testing.assert_array_equal(out[k * (n2 - 1), :3], point)
        moved = np.flatnonzero(np.any(out[:, :3] != fine[:, :3], axis=1))
        if k <= 5:
            assert moved.max() <= 5 * (n2 - 1) + cfg.blend_half_window  # the push (fine 54..96) untouched
    assert ks == {1, 2, 3, 4, 5, 14} and none == 0  # slot 14 is after every split (i <= N1 - 3)
    early = RecipeConfig(perturb_prob=1.0, referring_slots=[1, 2, 3])
    for seed in range(100):
        _, i, k, _ = apply_recipe(np.random.default_rng(seed), fine, n1, n2, early)
        assert (k is None) == (i >= 3)  # no listed slot after the split: no referring action
    paper = RecipeConfig(perturb_prob=1.0)
    a = apply_recipe(np.random.default_rng(3), fine, n1, n2, paper)
    b = apply_recipe(np.random.default_rng(3), fine, n1, n2, RecipeConfig(perturb_prob=1.0, referring_slots=[]))
    assert a[1:3] == b[1:3] and np.array_equal(a[0], b[0])
