"""Bags with single malformed messages or garbage metadata (issue 11, item 8)."""
import numpy as np
import pytest
from helpers.synthetic_episode import synthetic_log

from rev_ros.bags import BagWriter, CorruptBagError, layout, read_episode, write_episode
from rev_ros.bags import messages as bm
from rev_ros.bags.read import KEY_SKIPPED

NAMES = list(layout.JOINT_STATE_NAMES)


def _bag_with(tmp_path, joint_msgs, cmd_msgs=(), storage='sqlite3'):
    topics = {layout.JOINT_STATES: layout.JOINT_STATE_TYPE, layout.COLOR_IMAGE: layout.IMAGE_TYPE,
              layout.JOINT_CTRL_SINGLE: layout.JOINT_STATE_TYPE}
    image = bm.rgb_image(1.0, np.zeros((4, 4, 3), np.uint8), 'cam')
    with BagWriter(tmp_path / 'ep', storage, topics) as writer:
        for topic, msgs in ((layout.JOINT_STATES, joint_msgs), (layout.JOINT_CTRL_SINGLE, cmd_msgs),
                            (layout.COLOR_IMAGE, [image])):
            for msg in msgs:
                writer.write(topic, bm.seconds_to_ns(bm.stamp_seconds(msg)), bm.serialize(msg))
    return tmp_path / 'ep'


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_one_malformed_joint_state_is_skipped_and_counted(tmp_path, storage, caplog):
    good = [bm.joint_state(1.0 + 0.1 * i, NAMES, np.full(7, 0.01 * i)) for i in range(5)]
    fuzzed = bm.joint_state(1.25, NAMES, np.zeros(6))  # 7 names, 6 positions (rosbags reads it)
    short_cmd = bm.joint_state(1.3, [], np.zeros(3))
    cmds = [bm.joint_state(1.0, [], np.zeros(7)), short_cmd]
    log = read_episode(_bag_with(tmp_path, good[:3] + [fuzzed] + good[3:], cmds, storage))
    np.testing.assert_allclose(log.q[:, 0], 0.01 * np.arange(5))
    assert log.cmd.shape == (1, 7)
    assert log.metadata[KEY_SKIPPED] == {layout.JOINT_STATES: 1, layout.JOINT_CTRL_SINGLE: 1}
    assert 'skipped malformed messages' in caplog.text


def test_all_malformed_joint_states_still_reject_the_bag(tmp_path):
    bad = [bm.joint_state(1.0, NAMES, np.zeros(6))]
    with pytest.raises(Exception, match='7 names but 6 positions'):
        read_episode(_bag_with(tmp_path, bad))


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_garbage_metadata_with_recover_names_the_file(tmp_path, storage):
    bag = write_episode(tmp_path / 'ep', synthetic_log(steps=10, frames=5, depth=False), storage=storage)
    (bag / 'metadata.yaml').write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    for recover in (True, False):
        with pytest.raises(CorruptBagError, match='metadata.yaml is not text') as err:
            read_episode(bag, recover=recover)
        assert err.value.path == bag
