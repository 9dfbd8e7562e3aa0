"""Episode bags: exact round trip, order-independent joints, encodings, and clear errors for bad bags."""
import shutil

import numpy as np
import pytest
from helpers.synthetic_episode import synthetic_log
from rosbags.rosbag2 import Reader

from rev_ros.bags import (BagWriter, CorruptBagError, MissingTopicError, WrongRobotError, layout,
                          load_episodes, read_episode, write_episode)
from rev_ros.bags import messages as bm


@pytest.mark.parametrize('storage, compress', [('mcap', False), ('mcap', True), ('sqlite3', False)])
def test_round_trip_is_exact(tmp_path, storage, compress):
    log = synthetic_log()
    bag = write_episode(tmp_path / 'ep', log, storage=storage, compress=compress)
    back = read_episode(bag)
    for name in ('joint_times', 'q', 'qd', 'gripper', 'cmd_times', 'cmd', 'image_times'):
        np.testing.assert_allclose(getattr(back, name), getattr(log, name), atol=1e-9, rtol=0, err_msg=name)
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.rgb, log.rgb)
    np.testing.assert_array_equal(back.depth, log.depth)
    np.testing.assert_array_equal(back.camera.k, log.camera.k)
    np.testing.assert_array_equal(back.camera.base_T_camera, log.camera.base_T_camera)
    assert (back.camera.width, back.camera.height) == (log.camera.width, log.camera.height)
    assert back.metadata == log.metadata


def test_commanded_targets_round_trip_and_are_optional(tmp_path):
    log = synthetic_log(targets=True)
    back = read_episode(write_episode(tmp_path / 'with', log))
    np.testing.assert_allclose(back.target_times, log.target_times, atol=1e-9, rtol=0)
    np.testing.assert_allclose(back.targets, log.targets, atol=1e-12, rtol=0)
    plain = read_episode(write_episode(tmp_path / 'without', synthetic_log()))
    assert plain.targets is None and plain.target_times is None
    log.targets = log.targets[:-1]
    with pytest.raises(ValueError, match='targets'):
        write_episode(tmp_path / 'bad', log)


def test_bag_is_standard_rosbag2_with_matching_log_times(tmp_path):
    log = synthetic_log(depth=False)
    bag = write_episode(tmp_path / 'ep', log, storage='mcap')
    with Reader(bag) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types[layout.JOINT_STATES] == 'sensor_msgs/msg/JointState'
        assert types[layout.COLOR_IMAGE] == 'sensor_msgs/msg/Image'
        assert layout.DEPTH_IMAGE not in types
        assert reader.storage.metadata.custom[layout.KEY_FORMAT] == layout.FORMAT_VERSION
        for conn, t_ns, raw in reader.messages():
            msg = bm.deserialize(raw, conn.msgtype)
            stamp = msg.transforms[0].header.stamp if conn.topic == layout.TF_STATIC else msg.header.stamp
            assert t_ns == stamp.sec * 10**9 + stamp.nanosec
    back = read_episode(bag)
    assert back.depth is None
    image = bm.deserialize(bm.serialize(bm.rgb_image(1.0, log.rgb[0], 'cam')), layout.IMAGE_TYPE)
    assert (image.encoding, image.step) == ('rgb8', log.rgb.shape[2] * 3)


def write_custom(bag_dir, joint_msgs, image_msgs, topics=None):
    """A bag written message by message (for foreign joint orders, encodings and broken bags)."""
    topics = topics or {layout.JOINT_STATES: layout.JOINT_STATE_TYPE, layout.COLOR_IMAGE: layout.IMAGE_TYPE}
    with BagWriter(bag_dir, 'sqlite3', topics) as writer:
        for topic, msgs in ((layout.JOINT_STATES, joint_msgs), (layout.COLOR_IMAGE, image_msgs)):
            for msg in msgs:
                writer.write(topic, bm.seconds_to_ns(bm.stamp_seconds(msg)), bm.serialize(msg))
    return bag_dir


def test_joints_by_name_and_fingers_and_padded_bgr(tmp_path):
    q = np.arange(6) * 0.1
    names = ['joint8', 'joint3', 'joint1', 'joint7', 'joint6', 'joint2', 'joint5', 'joint4']
    value = {'joint7': -0.02, 'joint8': 0.015, **{f'joint{i + 1}': q[i] for i in range(6)}}
    joints = [bm.joint_state(1.0, names, [value[n] for n in names])]
    rgb = np.random.default_rng(1).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    padded = np.zeros((5, 7 * 3 + 3), np.uint8)
    padded[:, :21] = rgb[..., ::-1].reshape(5, 21)  # bgr8 with 3 bytes of row padding
    img = bm.rgb_image(1.0, rgb, 'cam')
    img.encoding, img.step, img.data = 'bgr8', 24, padded.reshape(-1)
    log = read_episode(write_custom(tmp_path / 'ep', joints, [img]))
    np.testing.assert_allclose(log.q[0], q)
    assert log.gripper[0] == pytest.approx(0.035)
    np.testing.assert_array_equal(log.rgb[0], rgb)
    assert log.cmd.shape == (0, 7) and log.camera is None


def test_bag_from_another_robot_is_rejected(tmp_path):
    joints = [bm.joint_state(1.0, ['shoulder_pan', 'elbow', 'wrist_1'], [0.0, 0.1, 0.2])]
    images = [bm.rgb_image(1.0, np.zeros((4, 4, 3), np.uint8), 'cam')]
    with pytest.raises(WrongRobotError, match=r"joint names \['shoulder_pan'.*not the PiPER joints joint1..joint6"):
        read_episode(write_custom(tmp_path / 'ur', joints, images))


def test_missing_topics_are_named(tmp_path):
    joints = [bm.joint_state(1.0, layout.JOINT_STATE_NAMES, np.zeros(7))]
    bag = write_custom(tmp_path / 'noimg', joints, [], topics={layout.JOINT_STATES: layout.JOINT_STATE_TYPE})
    with pytest.raises(MissingTopicError, match=f"bag {bag}: matches no bag profile; closest 'rev' lacks color "
                                                r"\(/camera/color/image_raw \|"):
        read_episode(bag)
    bag2 = write_custom(tmp_path / 'empty', joints, [])
    with pytest.raises(MissingTopicError, match='has no /camera/color/image_raw messages'):
        read_episode(bag2)


def break_bag(bag, how: str):
    """Damage a bag: truncate / garble its storage file or delete its metadata."""
    storage = next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))
    if how == 'truncate':
        with open(storage, 'r+b') as f:
            f.truncate(storage.stat().st_size // 2)
    elif how == 'garbage':
        storage.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    elif how == 'no_metadata':
        (bag / 'metadata.yaml').unlink()
    elif how == 'bad_yaml':
        (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n')
    return storage


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('how', ['truncate', 'garbage', 'no_metadata', 'bad_yaml'])
def test_corrupt_bag_gives_clear_error_and_others_load(tmp_path, storage, how):
    log = synthetic_log(steps=10, frames=5, depth=False)
    for name in ('a_good', 'b_bad', 'c_good'):
        write_episode(tmp_path / name, log, storage=storage)
    break_bag(tmp_path / 'b_bad', how)
    with pytest.raises(CorruptBagError) as err:
        read_episode(tmp_path / 'b_bad')
    assert str(tmp_path / 'b_bad') in str(err.value) and err.value.reason
    episodes, errors = load_episodes(tmp_path)
    assert len(episodes) == 2 and [e.path.name for e in errors] == ['b_bad']
    np.testing.assert_array_equal(episodes[1].rgb, log.rgb)
    with pytest.raises(CorruptBagError):
        load_episodes(tmp_path, skip_bad=False)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_missing_metadata_can_be_recovered_from_storage(tmp_path, storage):
    log = synthetic_log(steps=10, frames=5)
    bag = write_episode(tmp_path / 'ep', log, storage=storage)
    break_bag(bag, 'no_metadata')
    back = read_episode(bag, recover=True)
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.rgb, log.rgb)
    np.testing.assert_allclose(back.camera.base_T_camera, log.camera.base_T_camera, atol=1e-12)  # /tf_static


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_unclosed_writer_keeps_flushed_prefix(tmp_path, storage):
    """A writer that dies without close keeps what flush() wrote (mcap: salvaged with recover=True)."""
    topics = {layout.JOINT_STATES: layout.JOINT_STATE_TYPE, layout.COLOR_IMAGE: layout.IMAGE_TYPE}
    writer = BagWriter(tmp_path / 'ep', storage, topics, {layout.KEY_EPISODE: '{"task": "lift"}'})
    for i in range(20):
        t = 1.0 + i / 30
        writer.write(layout.JOINT_STATES, bm.seconds_to_ns(t),
                     bm.serialize(bm.joint_state(t, layout.JOINT_STATE_NAMES, np.full(7, i))))
        writer.write(layout.COLOR_IMAGE, bm.seconds_to_ns(t),
                     bm.serialize(bm.rgb_image(t, np.full((4, 4, 3), i, np.uint8), 'cam')))
        if i in (5, 11):
            writer.flush()
    shutil.copytree(tmp_path / 'ep', tmp_path / 'copy')  # the files as a kill would leave them
    if storage == 'sqlite3':
        writer._writer.storage.conn.close()  # process gone: uncommitted rows lost
        log = read_episode(tmp_path / 'copy')
    else:
        with pytest.raises(CorruptBagError, match='recover=True'):
            read_episode(tmp_path / 'copy')
        log = read_episode(tmp_path / 'copy', recover=True)
    np.testing.assert_array_equal(log.q[:, 0], np.arange(12))
    np.testing.assert_array_equal(log.rgb[:, 0, 0, 0], np.arange(12))
    assert log.metadata == {'task': 'lift'}


def test_salvage_of_truncated_mcap_keeps_whole_chunks(tmp_path):
    log = synthetic_log(steps=240, frames=120, size=(64, 64))  # 3.4 MB: three 1 MiB chunks
    bag = write_episode(tmp_path / 'ep', log, storage='mcap')
    break_bag(bag, 'truncate')
    back = read_episode(bag, recover=True)
    n = len(back.joint_times)
    assert 0 < n < len(log.joint_times)
    np.testing.assert_array_equal(back.q, log.q[:n])
    np.testing.assert_array_equal(back.rgb, log.rgb[:len(back.image_times)])


def test_bags_behind_symbolic_links_are_found_once(tmp_path):
    """A training set picked out of a larger folder by links (`rev train --bags subset/`)."""
    from rev_ros.bags import find_bags
    for i in range(3):
        write_episode(tmp_path / 'all' / f'ep{i}', synthetic_log())
    subset = tmp_path / 'subset'
    subset.mkdir()
    for i in (0, 2):
        (subset / f'ep{i}').symlink_to(tmp_path / 'all' / f'ep{i}', target_is_directory=True)
    (subset / 'again').symlink_to(tmp_path / 'all' / 'ep0', target_is_directory=True)  # the same bag twice
    (subset / 'loop').symlink_to(subset, target_is_directory=True)
    found = find_bags(subset)
    assert sorted(p.resolve().name for p in found) == ['ep0', 'ep2'], found
    assert len(find_bags(tmp_path / 'all')) == 3
    episodes, errors = load_episodes(subset)
    assert len(episodes) == 2 and not errors, errors
