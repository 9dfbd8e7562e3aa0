"""Bags from outside the project: written by rosbags' own Writer in the vendor + RealSense layout,
the project's live topic names (no custom_data), agx_arm_ros; profiles, splitting, bad bags."""
import numpy as np
import pytest
import yaml
from helpers.foreign_bags import to_realsense, write_bag
from helpers.synthetic_episode import synthetic_log
from helpers.tiny_policy import TINY_TRAIN_YAML

from rev_ros.bags import MissingTopicError, WrongRobotError, load_episodes, read_episode
from rev_ros.bags.demonstrations import demonstrations_from_bags
from rev_ros.bags.profiles import load_profile, match_profile
from rev_ros.bags.read import read_episodes
from rev_ros.bags.split import SplitRule


def cycle_log(seed=0, steps=90):
    """A synthetic episode whose gripper command closes in the middle third and opens again."""
    log = synthetic_log(steps=steps, frames=30, size=(48, 48), seed=seed, t0=0.0)
    third = np.arange(steps) // (steps // 3)
    log.cmd[:, 6] = np.where(third == 1, 0.0, 0.08)
    log.metadata = {}
    return log


@pytest.fixture
def kin():
    from rev_ros.arm.kinematics import PiperKinematics
    return PiperKinematics()


@pytest.mark.parametrize('color', ['png', 'jpeg', 'raw'])
def test_vendor_realsense_bag_reads_at_640x480(tmp_path, color):
    log = cycle_log()
    write_bag(tmp_path / 'bag', [log], 'vendor', color, size=(640, 480))
    back = read_episode(tmp_path / 'bag')
    assert back.provenance == {'bag_profile': 'piper_ros_realsense', 'extrinsics': 'tf_static'}
    assert back.metadata == {}  # no custom_data in such a bag
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.gripper, log.gripper)
    np.testing.assert_array_equal(back.cmd, log.cmd)
    assert back.rgb.shape == (30, 480, 640, 3) and back.depth.shape == (30, 480, 640)
    want_rgb, want_k, want_depth = to_realsense(log.rgb[3], log.camera.k, log.depth[3])
    tol = 40 if color == 'jpeg' else 0
    assert np.abs(back.rgb[3].astype(int) - want_rgb).mean() <= tol / 4
    np.testing.assert_allclose(back.depth[3], want_depth, atol=0.0006)  # 16UC1 mm
    np.testing.assert_allclose(back.camera.k, want_k)
    assert (back.camera.width, back.camera.height) == (640, 480)
    np.testing.assert_allclose(back.camera.base_T_camera, log.camera.base_T_camera, atol=1e-12)


def test_live_names_without_custom_data_or_targets(tmp_path, kin):
    log = cycle_log()
    write_bag(tmp_path / 'bag', [log], 'live')
    back = read_episode(tmp_path / 'bag')
    assert back.provenance == {'bag_profile': 'rev', 'extrinsics': ''}
    np.testing.assert_allclose(back.gripper, log.gripper)  # the two finger joints together
    assert back.targets is None and not np.any(np.isfinite(back.camera.base_T_camera))
    demos, used, skipped = demonstrations_from_bags(tmp_path, labels='commanded', kin=kin)
    assert len(demos) == 1 and not skipped
    np.testing.assert_allclose(demos[0].tcp[:, :3], [kin.fk(c[:6]).position for c in log.cmd], atol=1e-12)


def test_agx_arm_ros_bag(tmp_path):
    log = cycle_log()
    write_bag(tmp_path / 'bag', [log], 'agx', 'raw')
    back = read_episode(tmp_path / 'bag')
    assert back.provenance['bag_profile'] == 'agx_arm_ros'
    np.testing.assert_array_equal(back.cmd, log.cmd)
    np.testing.assert_array_equal(back.rgb, log.rgb)


def test_matching_override_and_no_match(tmp_path):
    log = cycle_log()
    write_bag(tmp_path / 'vendor', [log], 'vendor', 'png')
    with pytest.raises(MissingTopicError, match=r"lacks joint_states \(/joint_states\).*of bag profile 'rev'"):
        read_episode(tmp_path / 'vendor', profile='rev')
    vendor_topics = {'/joint_states_single': 'sensor_msgs/msg/JointState',
                     '/camera/camera/color/image_raw/compressed': 'sensor_msgs/msg/CompressedImage'}
    assert match_profile(vendor_topics)[0].name == 'piper_ros_realsense'
    # a running stack's bag holds both /joint_states and the vendor-named /joint_states_single
    both = {**vendor_topics, '/joint_states': 'sensor_msgs/msg/JointState',
            '/camera/color/image_raw': 'sensor_msgs/msg/Image'}
    assert match_profile(both)[0].name == 'rev'
    best, missing = match_profile({'/chatter': 'std_msgs/msg/String'})
    assert best is None and set(missing) == {'rev', 'piper_ros_realsense', 'agx_arm_ros'}
    with pytest.raises(ValueError, match='unknown bag profile'):
        load_profile('no_such_profile')


def test_vendor_joint_names_are_not_taken_for_ours(tmp_path):
    """joint0..joint6 contains joint1..joint6: forcing the 'rev' naming must refuse, not shift joints."""
    log = cycle_log()
    write_bag(tmp_path / 'vendor', [log], 'vendor', 'png')
    custom = yaml.safe_load(load_profile('piper_ros_realsense').path and
                            open(load_profile('piper_ros_realsense').path).read())
    custom['joint_names'] = 'rev'
    (tmp_path / 'p.yaml').write_text(yaml.safe_dump(custom))
    with pytest.raises(WrongRobotError, match='not the PiPER joints joint1..joint6'):
        read_episode(tmp_path / 'vendor', profile=tmp_path / 'p.yaml')


def test_calibration_yaml_when_no_tf(tmp_path):
    log = cycle_log()
    write_bag(tmp_path / 'live', [log], 'live')
    custom = yaml.safe_load(open(load_profile('rev').path).read())
    custom['calibration'] = 'camera.yaml'
    (tmp_path / 'p.yaml').write_text(yaml.safe_dump(custom))
    (tmp_path / 'camera.yaml').write_text(yaml.safe_dump({'base_T_camera': log.camera.base_T_camera.tolist()}))
    back = read_episode(tmp_path / 'live', profile=tmp_path / 'p.yaml')
    assert back.provenance['extrinsics'] == 'calibration'
    np.testing.assert_allclose(back.camera.base_T_camera, log.camera.base_T_camera)


@pytest.mark.parametrize('marker', ['empty', 'bool'])
def test_session_bag_split_at_markers(tmp_path, marker):
    logs = [cycle_log(seed=s) for s in range(3)]
    spans = write_bag(tmp_path / 'session', logs, 'vendor', 'png', marker=marker)
    lines = []
    pieces = read_episodes(tmp_path / 'session', report=lines.append)
    assert len(pieces) == 3 and 'split by episode markers into 3 episode(s)' in lines[0]
    for piece, log, (t0, t1) in zip(pieces, logs, spans):
        np.testing.assert_array_equal(piece.q, log.q)
        assert len(piece.image_times) == len(log.image_times)
        assert piece.joint_times[0] == pytest.approx(t0) and piece.joint_times[-1] == pytest.approx(t1)


@pytest.mark.parametrize('rule', [SplitRule(gripper_cycle=True), SplitRule(gap_s=2.0)], ids=['gripper', 'gap'])
def test_session_bag_split_by_gripper_cycle_or_idle_gap(tmp_path, rule):
    logs = [cycle_log(seed=s) for s in range(3)]
    write_bag(tmp_path / 'session', logs, 'vendor', 'png', gap_s=3.0)
    assert len(read_episodes(tmp_path / 'session')) == 1  # unsplit without a rule
    lines = []
    pieces = read_episodes(tmp_path / 'session', rule=rule, report=lines.append)
    assert len(pieces) == 3, lines
    for piece, log in zip(pieces, logs):
        np.testing.assert_array_equal(piece.q, log.q)
        np.testing.assert_array_equal(piece.cmd, log.cmd)
    assert 'episode(s): ' in lines[0]


def test_bad_bags_are_skipped_whole_and_counted(tmp_path, kin):
    write_bag(tmp_path / 'a_good', [cycle_log()], 'vendor', 'png')
    other = cycle_log()
    write_bag(tmp_path / 'b_ur5', [other], 'agx', 'raw')
    (tmp_path / 'c_broken').mkdir()
    (tmp_path / 'c_broken' / 'metadata.yaml').write_text('not: [a bag')
    import rosbags.rosbag2 as r2
    w = r2.Writer(tmp_path / 'd_chatter', version=9)
    w.open()
    w.close()
    # make the agx bag's joint names another robot's by rewriting with a custom profile
    lines = []
    demos, used, skipped = demonstrations_from_bags(tmp_path, labels='commanded', kin=kin, warn=lines.append,
                                                    profile=None)
    assert len(demos) == 2 and len(skipped) == 2
    assert sorted(s.rsplit('/', 1)[-1] for s in skipped) == ['c_broken', 'd_chatter']
    assert len([ln for ln in lines if ln.startswith('warning: skipping bag')]) == 2
    assert any('matches no bag profile' in ln for ln in lines)
    episodes, errors = load_episodes(tmp_path)
    assert len(episodes) == 2 and len(errors) == 2


def _rev(*args, timeout=600):  # a guard against hangs on a loaded machine, not a speed check
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', *args], capture_output=True, text=True,
                          timeout=timeout)
    return proc.returncode, proc.stdout + proc.stderr


@pytest.mark.slow
def test_teleop_recording_trains_with_no_flag(tmp_path, kin):
    """`rev record-demos --as-teleop` bags hold no targets and no custom_data; re-framed at 640x480
    JPEG by rosbags' Writer, and as the live topic names, `rev train` takes them with no flag."""
    from rosbags.rosbag2 import Reader
    rc, out = _rev('record-demos', '--task', 'lift', '--episodes', '2', '--out', str(tmp_path / 'tele'), '--as-teleop')
    assert rc == 0, out
    rc, out = _rev('record-demos', '--task', 'lift', '--episodes', '1', '--out', str(tmp_path / 'own'))
    assert rc == 0, out
    bag = tmp_path / 'tele' / 'lift_seed00000'
    with Reader(bag) as reader:
        topics = {c.topic for c in reader.connections}
        info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        assert not info.get('custom_data')
        names = next(_first_names(reader))
    assert '/rev/target_pose' not in topics and '/joint_states_single' in topics
    assert names == [f'joint{i}' for i in range(7)]
    # the leader arm's FK reproduces the expert's tcp targets
    tele = demonstrations_from_bags(bag, labels='commanded', kin=kin)[0][0]
    own = demonstrations_from_bags(tmp_path / 'own', labels='commanded', kin=kin)[0][0]
    np.testing.assert_allclose(tele.tcp[:, :3], own.tcp[:, :3], atol=5e-4)
    np.testing.assert_array_equal(tele.gripper, own.gripper)
    np.testing.assert_array_equal(tele.images, own.images)  # png is lossless
    logs = [read_episode(b) for b in sorted((tmp_path / 'tele').glob('lift_seed*'))]
    write_bag(tmp_path / 'foreign' / 'vendor0', logs[:1], 'vendor', 'jpeg', size=(640, 480))
    write_bag(tmp_path / 'foreign' / 'live1', logs[1:], 'live')
    (tmp_path / 'tiny.yaml').write_text(TINY_TRAIN_YAML)
    rc, out = _rev('bags', 'inspect', str(tmp_path / 'foreign'))
    assert rc == 0 and 'piper_ros_realsense' in out and '640x480 px' in out and '2 trainable episode(s)' in out, out
    rc, out = _rev('train', '--task', 'lift', '--bags', str(tmp_path / 'foreign'), '--out', str(tmp_path / 'ckpt'),
                   '--config', str(tmp_path / 'tiny.yaml'), '--steps', '2', '--threads', '1')
    assert rc == 0 and '2 demonstration(s) from 2 bag(s); 0 bag(s) skipped' in out, out
    (tmp_path / 'junk' / 'x').mkdir(parents=True)
    (tmp_path / 'junk' / 'x' / 'metadata.yaml').write_text('not: [a bag')
    rc, out = _rev('bags', 'inspect', str(tmp_path / 'junk'))
    assert rc == 1 and 'NOT USABLE' in out and '0 trainable episode(s)' in out


def _first_names(reader):
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    conn = [c for c in reader.connections if c.topic == '/joint_states_single']
    for c, _t, raw in reader.messages(connections=conn):
        yield list(ts.deserialize_cdr(raw, c.msgtype).name)

