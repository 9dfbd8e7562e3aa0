"""demonstration_from_episode: FK consistency, gripper binarisation, time alignment, hemispheres."""
import numpy as np
import pytest
from helpers.synthetic_episode import synthetic_log

from rev_ros.bags import read_episode, write_episode
from rev_ros.bags.demonstrations import continuous_quaternions, demonstration_from_episode, held_values
from rev_ros.arm.kinematics import PiperKinematics


@pytest.fixture(scope='module')
def kin():
    return PiperKinematics()


def test_tcp_is_fk_of_recorded_joints(kin):
    log = synthetic_log()
    demo = demonstration_from_episode(log, kin)
    for t in (0, 17, len(log.q) - 1):
        pose = kin.fk(log.q[t])
        np.testing.assert_allclose(demo.tcp[t, :3], pose.position, atol=1e-12)
        quat = pose.quaternion_xyzw
        assert abs(abs(np.dot(demo.tcp[t, 3:], quat)) - 1.0) < 1e-9  # same rotation (up to sign)
    assert np.all(np.sum(demo.tcp[1:, 3:] * demo.tcp[:-1, 3:], axis=1) >= 0)


def test_time_base_starts_at_first_joint_sample(kin):
    log = synthetic_log(t0=5.0)
    log.image_times = np.concatenate([[4.9], log.image_times])  # a frame before the first joint sample
    log.rgb = np.concatenate([log.rgb[:1], log.rgb])
    demo = demonstration_from_episode(log, kin)
    assert demo.times[0] == 0.0
    np.testing.assert_allclose(demo.times, log.joint_times - 5.0)
    np.testing.assert_allclose(demo.image_times, log.image_times[1:][log.image_times[1:] <= log.joint_times[-1]] - 5.0)
    assert demo.image_times[0] >= 0
    np.testing.assert_array_equal(demo.images[0], log.rgb[1])


def test_gripper_from_commands_with_hold(kin):
    log = synthetic_log(steps=40)
    # commands: open for the first half, closed after (commands lag samples by 5 ms)
    demo = demonstration_from_episode(log, kin)
    expected = (held_values(log.joint_times, log.cmd_times, log.cmd[:, 6]) < 0.04).astype(float)
    np.testing.assert_array_equal(demo.gripper, expected)
    first_closed_cmd = log.cmd_times[np.argmax(log.cmd[:, 6] < 0.04)]
    assert np.all(demo.gripper[log.joint_times < first_closed_cmd] == 0)
    assert np.all(demo.gripper[log.joint_times >= first_closed_cmd] == 1)
    # 0.039 m commanded -> closed, 0.041 -> open
    log.cmd[:, 6] = np.where(np.arange(40) % 2, 0.039, 0.041)
    log.cmd_times = log.joint_times.copy()
    np.testing.assert_array_equal(demonstration_from_episode(log, kin).gripper, np.arange(40) % 2)


def test_gripper_falls_back_to_measured_opening(kin):
    log = synthetic_log(steps=40)
    log.cmd_times, log.cmd = np.zeros(0), np.zeros((0, 7))
    demo = demonstration_from_episode(log, kin)
    np.testing.assert_array_equal(demo.gripper, (log.gripper < 0.04).astype(float))
    assert 0 < demo.gripper.sum() < 40


def test_quaternions_stay_on_one_hemisphere():
    quats = np.array([[0, 0, 0.1, 0.995], [0, 0, -0.1, -0.995], [0, 0, 0.2, 0.98]])
    out = continuous_quaternions(quats)
    np.testing.assert_allclose(out[1], -quats[1])
    assert np.all(np.sum(out[1:] * out[:-1], axis=1) > 0)


def test_from_bag_equals_from_log(tmp_path, kin):
    log = synthetic_log()
    back = read_episode(write_episode(tmp_path / 'ep', log, 'sqlite3'))
    a, b = demonstration_from_episode(log, kin), demonstration_from_episode(back, kin)
    np.testing.assert_allclose(a.tcp, b.tcp, atol=1e-12)
    np.testing.assert_array_equal(a.gripper, b.gripper)
    np.testing.assert_array_equal(a.images, b.images)


def test_too_short_episode_is_rejected(kin):
    log = synthetic_log()
    log.image_times = log.image_times + 100.0
    with pytest.raises(ValueError, match='no camera frame'):
        demonstration_from_episode(log, kin)
    log = synthetic_log()
    log.q[3, 2] = np.nan
    with pytest.raises(ValueError, match='NaN'):
        demonstration_from_episode(log, kin)


def test_from_bags_skips_other_tasks_failed_and_broken(tmp_path, kin):
    from rev_ros.bags.demonstrations import demonstrations_from_bags
    for name, meta in (('a_ok', {'task': 'lift', 'success': True}), ('b_push', {'task': 'push', 'success': True}),
                       ('c_failed', {'task': 'lift', 'success': False}), ('d_via', {'task': 'lift-via'}),
                       ('e_unknown', {})):
        log = synthetic_log(depth=False)
        log.metadata = meta
        write_episode(tmp_path / name, log, 'sqlite3')
    (tmp_path / 'f_broken').mkdir()
    (tmp_path / 'f_broken' / 'f_broken.db3').write_bytes(b'garbage' * 100)
    (tmp_path / 'f_broken' / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}')
    warnings = []
    demos, used, skipped = demonstrations_from_bags(tmp_path, 'lift', warn=warnings.append, kin=kin)
    assert [p.split('/')[-1] for p in used] == ['a_ok', 'd_via', 'e_unknown'] and len(demos) == 3
    assert {p.split('/')[-1] for p in skipped} == {'b_push', 'c_failed', 'f_broken'}
    assert any('f_broken' in w and 'metadata key is missing' in w for w in warnings), warnings
    _demos, used, _skipped = demonstrations_from_bags(tmp_path, 'lift', include_failed=True, warn=warnings.append,
                                                      kin=kin)
    assert len(used) == 4


def test_commanded_labels_are_the_recorded_targets(kin):
    log = synthetic_log(targets=True, t0=5.0)
    demo = demonstration_from_episode(log, kin, labels='commanded')
    np.testing.assert_allclose(demo.times, log.target_times - 5.0)
    np.testing.assert_allclose(demo.tcp[:, :3], log.targets[:, :3])
    assert np.all(np.abs(np.sum(demo.tcp[:, 3:] * log.targets[:, 3:], axis=1)) > 1 - 1e-12)
    # the gripper is the command held at each target stamp (commands lag the stamps by 5 ms)
    np.testing.assert_array_equal(demo.gripper[:3], 0.0)
    assert demo.gripper[-1] == 1.0
    measured = demonstration_from_episode(log, kin)
    assert not np.allclose(measured.tcp[:, :3], demo.tcp[:, :3])  # FK of the joints is another path
    no_targets = synthetic_log()  # then the labels are FK of the joint commands
    from_cmd = demonstration_from_episode(no_targets, kin, labels='commanded')
    np.testing.assert_allclose(from_cmd.times, no_targets.cmd_times - no_targets.joint_times[0])
    np.testing.assert_allclose(from_cmd.tcp[:, :3], [kin.fk(c[:6]).position for c in no_targets.cmd], atol=1e-12)
    np.testing.assert_array_equal(from_cmd.gripper, (no_targets.cmd[:, 6] < 0.04).astype(float))
    no_targets.cmd_times, no_targets.cmd = np.zeros(0), np.zeros((0, 7))
    with pytest.raises(ValueError, match='joint commands .* or the /rev/target_pose stream'):
        demonstration_from_episode(no_targets, kin, labels='commanded')
    with pytest.raises(ValueError, match='labels'):
        demonstration_from_episode(log, kin, labels='planned')
