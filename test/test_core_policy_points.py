"""RevPolicy with several referring points and a moving point (untrained tiny model: the
slot order and the masked translations hold without training)."""
import numpy as np
import pytest

from helpers.tiny_policy import observation, tiny_parts, tiny_policy

N1, N2 = 8, 5


@pytest.fixture(scope='module')
def parts():
    return tiny_parts(N1, N2)


_policy = tiny_policy
_obs = observation


POINTS = np.array([[0.30, 0.0, 0.30], [0.32, 0.08, 0.25], [0.28, -0.06, 0.20]])


@pytest.mark.parametrize('count', [2, 3])
def test_points_get_increasing_slots_and_are_hit_exactly(parts, count):
    pol, demo = _policy(parts)
    assert pol.set_referring_points(POINTS[:count]) == 'new'
    seg = pol.step(_obs(pol, demo))
    ks = seg.ks
    assert len(ks) == count and all(k is not None for k in ks)
    assert 0 < ks[0] and all(a < b for a, b in zip(ks, ks[1:])) and ks[-1] <= N1 - 1
    for k, p in zip(ks, POINTS[:count]):
        np.testing.assert_array_equal(seg.anchors[k, :3], p)  # every assigned anchor masked
    poses = [seg.poses[:, :3]]
    while not pol.done:
        poses.append(pol.step(_obs(pol, demo)).poses[:, :3])
    poses = np.concatenate(poses)
    for p in POINTS[:count]:
        assert np.min(np.linalg.norm(poses - p, axis=1)) == 0.0
    assert all(pol.reached(j) for j in range(count))


def test_more_points_than_free_slots_leaves_the_last_unassigned(parts):
    pol, demo = _policy(parts)
    many = np.stack([POINTS[0] + [0.0, 0.02 * j, 0.0] * np.ones(3) for j in range(N1 + 1)])
    pol.set_referring_points(many)
    seg = pol.step(_obs(pol, demo))
    assigned = [k for k in seg.ks if k is not None]
    assert assigned == list(range(1, N1)) and seg.ks[-1] is None


def test_small_moves_retarget_the_same_slot_without_restarting(parts):
    pol, demo = _policy(parts)
    pol.set_referring_points(POINTS[:1])
    pol.step(_obs(pol, demo))
    k, calls, history = pol.k, pol.tpp_calls, len(pol.history)
    assert k > pol.i, 'the tiny model put the slot right after the history: pick another point'
    moved = POINTS[0] + [0.0, 0.03, 0.0]
    assert pol.set_referring_points([moved]) == 'retargeted'
    seg = pol.step(_obs(pol, demo))
    assert pol.k == k and pol.tpp_calls == calls and len(pol.history) == history + 1
    if k > seg.i + 1 or k == seg.end_anchor:
        np.testing.assert_array_equal(seg.anchors[k, :3], moved)  # the constraint followed the point


def test_big_jump_is_a_new_point_and_reached_points_ignore_moves(parts):
    pol, demo = _policy(parts)
    pol.set_referring_points(POINTS[:1])
    while not pol.reached(0):
        pol.step(_obs(pol, demo))
    history = len(pol.history)
    assert pol.set_referring_points([POINTS[0] + [0.01, 0.0, 0.0]]) == 'retargeted'
    np.testing.assert_array_equal(pol.points[0], POINTS[0])  # a reached point stays where it was hit
    assert pol.set_referring_points([POINTS[0] + [0.0, 0.1, 0.0]]) == 'new'
    seg = pol.step(_obs(pol, demo))
    assert seg.i == 0 and len(pol.history) == 2 and history > 2
    assert pol.set_referring_points(None) == 'cleared' and pol.k is None


def test_a_reached_point_that_keeps_moving_restarts_nothing(parts):
    """A tracked point drifting on after it was passed (1 cm per step, 12 cm in all): every move
    is small, so the list stays the same; only its latest position is compared."""
    pol, demo = _policy(parts)
    pol.set_referring_points(POINTS[:1])
    while not pol.reached(0):
        pol.step(_obs(pol, demo))
    history = len(pol.history)
    for n in range(1, 13):
        assert pol.set_referring_points([POINTS[0] + [0.0, 0.01 * n, 0.0]]) == 'retargeted', n
    np.testing.assert_array_equal(pol.points[0], POINTS[0])
    if not pol.done:
        pol.step(_obs(pol, demo))
        assert len(pol.history) == history + 1


def test_the_callers_own_same_list_decision_stands(parts):
    """policy_node tracks a point per message and hands it over once per re-plan: its decision
    (new=False) keeps a 10 cm move the same list; new=True makes even a 1 mm move new."""
    pol, demo = _policy(parts)
    pol.set_referring_points(POINTS[:1])
    pol.step(_obs(pol, demo))
    history = len(pol.history)
    assert pol.set_referring_points([POINTS[0] + [0.0, 0.10, 0.0]], new=False) == 'retargeted'
    assert len(pol.history) == history
    assert pol.set_referring_points([POINTS[0] + [0.0, 0.101, 0.0]], new=True) == 'new'
    assert pol.set_referring_points(POINTS[:2], new=False) == 'new'  # another length is always new


def test_two_and_three_point_settings_are_in_approach_order():
    from sim_bridge.referring_points import SceneFacts, make_setting, moving_point
    from sim_bridge.tasks import load_task
    tcp, obj = np.array([0.15, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0]), np.array([0.3, 0.1, 0.02])
    facts = SceneFacts(load_task('pick_place'), 7, tcp, obj)
    for name, count in (('two_points', 2), ('three_points', 3)):
        points = make_setting(name, facts).points
        assert points.shape == (count, 3)
        progress = (points - tcp[:3]) @ (obj - tcp[:3])
        assert np.all(np.diff(progress) > 0), f'{name} points are not in approach order'
    moving = moving_point(facts)
    speed = np.linalg.norm(moving.motion(1.0) - moving.motion(0.0))
    assert 0.05 <= speed <= 0.10 or np.allclose(moving.motion(1.0), moving.motion(2.0))  # clipped at the edge
