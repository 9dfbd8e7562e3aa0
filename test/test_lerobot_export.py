"""`rev bags export-lerobot`: the export is a LeRobotDataset v3.0 as LeRobot's source defines it.

`check_lerobot_v3` reads the dataset back with pyarrow, json and imageio only, against the format
of LeRobot's src/lerobot/datasets/utils.py and lerobot_dataset.py (path templates, default
features, the meta/episodes columns), not against the writer's code. Input bags come from the
project's writer and from rosbags' own Writer (finger joints, bgr8 frames, no episode metadata).
"""
import argparse
import json
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers.synthetic_episode import synthetic_log
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from rev_ros.bags import write_episode
from rev_ros.bags.lerobot_export import export_lerobot
from rev_ros.cli.bags_export import add_export_parser

# The v3.0 format, as written in LeRobot's source (not imported from the exporter).
V3_DATA_PATH = 'data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet'
V3_VIDEO_PATH = 'videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4'
V3_DEFAULT_FEATURES = {
    'timestamp': {'dtype': 'float32', 'shape': [1], 'names': None},
    'frame_index': {'dtype': 'int64', 'shape': [1], 'names': None},
    'episode_index': {'dtype': 'int64', 'shape': [1], 'names': None},
    'index': {'dtype': 'int64', 'shape': [1], 'names': None},
    'task_index': {'dtype': 'int64', 'shape': [1], 'names': None},
}
INFO_KEYS = {'codebase_version', 'robot_type', 'total_episodes', 'total_frames', 'total_tasks', 'chunks_size',
             'data_files_size_in_mb', 'video_files_size_in_mb', 'fps', 'splits', 'data_path', 'video_path',
             'features'}
VIDEO_INFO_KEYS = {'video.height', 'video.width', 'video.codec', 'video.pix_fmt', 'video.is_depth_map',
                   'video.fps', 'video.channels', 'has_audio'}
EPISODE_COLUMNS = {'episode_index', 'tasks', 'length', 'data/chunk_index', 'data/file_index',
                   'dataset_from_index', 'dataset_to_index', 'meta/episodes/chunk_index', 'meta/episodes/file_index'}
STAT_KEYS = {'min', 'max', 'mean', 'std', 'count'}
ARROW_TYPES = {'float32': 'float', 'int64': 'int64', 'float64': 'double'}
JOINTS = ['joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6', 'gripper']


def _parquets(root: Path, folder: str) -> list:
    return sorted((root / folder).glob('*/*.parquet'))


def check_lerobot_v3(root: Path) -> dict:
    """Validate a dataset root; returns {'info', 'episodes' (rows), 'frames' (rows by episode), 'videos'}."""
    info = json.loads((root / 'meta' / 'info.json').read_text())
    assert info['codebase_version'] == 'v3.0'
    assert INFO_KEYS <= set(info), INFO_KEYS - set(info)
    assert isinstance(info['fps'], int) and info['fps'] > 0
    assert (info['data_path'], info['video_path']) == (V3_DATA_PATH, V3_VIDEO_PATH)
    features = info['features']
    for key, spec in V3_DEFAULT_FEATURES.items():
        assert features[key] == spec, key
    for key, spec in features.items():
        assert '/' not in key
        assert spec['dtype'] in ('float32', 'float64', 'int64', 'bool', 'string', 'image', 'video'), key
        assert isinstance(spec['shape'], list) and all(isinstance(n, int) and n > 0 for n in spec['shape'])
        if spec['names'] is not None and spec['dtype'] not in ('image', 'video'):
            assert len(spec['names']) == spec['shape'][0], key
    video_keys = [k for k, s in features.items() if s['dtype'] == 'video']
    for key in video_keys:
        spec = features[key]
        assert spec['names'] == ['height', 'width', 'channels'] and len(spec['shape']) == 3
        assert VIDEO_INFO_KEYS <= set(spec['info'])
        assert spec['info']['video.fps'] == info['fps']
        assert [spec['info']['video.height'], spec['info']['video.width']] == spec['shape'][:2]

    # meta/tasks.parquet: a pandas frame indexed by the task text, with task_index.
    tasks_table = pq.read_table(root / 'meta' / 'tasks.parquet')
    pandas_meta = json.loads(tasks_table.schema.metadata[b'pandas'])
    index_column = pandas_meta['index_columns'][0]
    tasks = dict(zip(tasks_table.column(index_column).to_pylist(), tasks_table.column('task_index').to_pylist()))
    assert sorted(tasks.values()) == list(range(info['total_tasks']))

    # meta/episodes: contiguous episode and frame ranges.
    episodes = [row for path in _parquets(root, 'meta/episodes') for row in pq.read_table(path).to_pylist()]
    episodes.sort(key=lambda r: r['episode_index'])
    assert [r['episode_index'] for r in episodes] == list(range(info['total_episodes']))
    assert info['splits'] == {'train': f'0:{info["total_episodes"]}'}
    expected_from = 0
    for row in episodes:
        assert EPISODE_COLUMNS <= set(row), EPISODE_COLUMNS - set(row)
        for key in video_keys:
            video_columns = ('chunk_index', 'file_index', 'from_timestamp', 'to_timestamp')
            assert {f'videos/{key}/{c}' for c in video_columns} <= set(row)
        assert row['dataset_from_index'] == expected_from
        assert row['dataset_to_index'] - row['dataset_from_index'] == row['length'] > 0
        assert all(t in tasks for t in row['tasks'])
        expected_from = row['dataset_to_index']
    assert expected_from == info['total_frames']

    # data/: parquet columns and dtypes as the features say; rows resolve from each episode's files.
    data_files = {}
    for row in episodes:
        path = root / info['data_path'].format(chunk_index=row['data/chunk_index'], file_index=row['data/file_index'])
        assert path.exists(), path
        data_files.setdefault(path, pq.read_table(path))
    frames = {}
    for path, table in data_files.items():
        plain = {k: s for k, s in features.items() if s['dtype'] not in ('video', 'image')}
        assert set(table.column_names) == set(plain), path
        for key, spec in plain.items():
            arrow = table.schema.field(key).type
            if spec['shape'] == [1]:
                assert str(arrow) == ARROW_TYPES[spec['dtype']], (key, arrow)
            else:
                assert str(arrow.value_type) == ARROW_TYPES[spec['dtype']] and arrow.list_size == spec['shape'][0]
        for row in table.to_pylist():
            frames.setdefault(row['episode_index'], []).append(row)
    fps = info['fps']
    for row in episodes:
        ep_frames = sorted(frames[row['episode_index']], key=lambda r: r['index'])
        assert len(ep_frames) == row['length']
        assert [f['index'] for f in ep_frames] == list(range(row['dataset_from_index'], row['dataset_to_index']))
        assert [f['frame_index'] for f in ep_frames] == list(range(row['length']))
        np.testing.assert_allclose([f['timestamp'] for f in ep_frames], np.arange(row['length']) / fps, atol=1e-5)
        names = {i: t for t, i in tasks.items()}
        assert {names[f['task_index']] for f in ep_frames} <= set(row['tasks'])

    # videos/: each file decodes to the frames its episodes claim, at the feature's shape.
    videos = {}
    for key in video_keys:
        by_file = {}
        for row in episodes:
            by_file.setdefault((row[f'videos/{key}/chunk_index'], row[f'videos/{key}/file_index']), []).append(row)
        for (chunk, file), rows in by_file.items():
            path = root / info['video_path'].format(video_key=key, chunk_index=chunk, file_index=file)
            assert path.exists(), path
            with imageio.get_reader(path, format='ffmpeg') as reader:
                decoded = np.stack([frame for frame in reader])  # (its len() is unknown: inf)
            assert list(decoded.shape[1:]) == features[key]['shape']
            assert len(decoded) == sum(r['length'] for r in rows)
            start = 0
            for r in sorted(rows, key=lambda r: r[f'videos/{key}/from_timestamp']):
                assert r[f'videos/{key}/from_timestamp'] == pytest.approx(start / fps, abs=1e-6)
                assert r[f'videos/{key}/to_timestamp'] == pytest.approx((start + r['length']) / fps, abs=1e-6)
                videos[(key, r['episode_index'])] = decoded[start:start + r['length']]
                start += r['length']

    # meta/stats.json: every feature, with LeRobot's stat shapes.
    stats = json.loads((root / 'meta' / 'stats.json').read_text())
    assert set(stats) == set(features)
    for key, entry in stats.items():
        assert STAT_KEYS <= set(entry), key
        shape = (3, 1, 1) if features[key]['dtype'] in ('video', 'image') else tuple(features[key]['shape'])
        for name, value in entry.items():
            assert np.shape(value) == ((1,) if name == 'count' else shape), (key, name)
        if features[key]['dtype'] not in ('video', 'image'):
            assert entry['count'] == [info['total_frames']]
    return {'info': info, 'episodes': episodes, 'frames': frames, 'videos': videos, 'stats': stats}


def held(times, values, at):
    """The latest value at or before each time (the first one before it), written out plainly."""
    out = []
    for t in at:
        before = [i for i, s in enumerate(times) if s <= t]
        out.append(values[before[-1] if before else 0])
    return np.array(out, np.float32)


def column(frames, key):
    return np.array([f[key] for f in sorted(frames, key=lambda f: f['index'])], np.float32)


def test_project_bags_export_as_lerobot_v3(tmp_path):
    logs = [synthetic_log(seed=i, frames=12 + 3 * i, steps=60) for i in range(3)]
    for i, log in enumerate(logs):
        write_episode(tmp_path / 'bags' / f'ep{i}', log, storage='mcap' if i % 2 else 'sqlite3')
    summary = export_lerobot(tmp_path / 'bags', tmp_path / 'out', progress=False)
    assert (summary['episodes'], summary['skipped'], summary['fps']) == (3, 0, 15)
    found = check_lerobot_v3(tmp_path / 'out')
    info = found['info']
    assert info['features']['observation.state']['names'] == JOINTS
    assert info['features']['action']['names'] == JOINTS
    assert info['features']['observation.images.color']['shape'] == [24, 32, 3]
    assert info['total_frames'] == sum(len(log.image_times) for log in logs)
    for i, log in enumerate(logs):
        frames = found['frames'][i]
        assert len(frames) == len(log.image_times)
        np.testing.assert_allclose(column(frames, 'action'), held(log.cmd_times, log.cmd, log.image_times))
        measured = np.column_stack([log.q, log.gripper])
        np.testing.assert_allclose(column(frames, 'observation.state'),
                                   held(log.joint_times, measured, log.image_times))
        assert found['videos'][('observation.images.color', i)].shape == log.rgb.shape
    assert found['episodes'][0]['tasks'] == ['lift']


def test_odd_frame_sizes_keep_their_shape(tmp_path):
    log = synthetic_log(size=(25, 33), frames=9)
    write_episode(tmp_path / 'bags' / 'ep', log)
    export_lerobot(tmp_path / 'bags', tmp_path / 'out', progress=False)
    found = check_lerobot_v3(tmp_path / 'out')
    assert found['videos'][('observation.images.color', 0)].shape == (9, 25, 33, 3)


def write_foreign_bag(path: Path, seconds=2.0, seed=0) -> dict:
    """A bag written with rosbags alone: joints by another name order with finger joints, bgr8
    frames at 10 Hz, jittered commands at 20 Hz, no custom_data; returns what it holds."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    JointState, Image = ts.types['sensor_msgs/msg/JointState'], ts.types['sensor_msgs/msg/Image']
    Header, Time = ts.types['std_msgs/msg/Header'], ts.types['builtin_interfaces/msg/Time']
    rng = np.random.default_rng(seed)

    def header(t):
        return Header(stamp=Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9))), frame_id='')

    t0 = 100.0
    joint_t = t0 + np.arange(0, seconds, 0.02)
    q = 0.3 * np.sin(np.outer(joint_t - t0, np.arange(1, 7)))
    finger = 0.02 + 0.01 * np.sin(joint_t - t0)
    cmd_t = np.sort(t0 + 0.003 + np.arange(0, seconds, 0.05) + rng.uniform(0, 0.01, int(np.ceil(seconds / 0.05))))
    cmd = np.column_stack([0.3 * np.cos(np.outer(cmd_t - t0, np.arange(1, 7))), np.linspace(0.07, 0.0, len(cmd_t))])
    image_t = t0 + 0.015 + np.arange(0, seconds - 0.05, 0.1)
    yy, xx = np.mgrid[0:30, 0:40]
    rgb = np.stack([np.stack([(xx * 6 + 10 * k) % 256, (yy * 8) % 256, np.full_like(xx, 40 + 5 * k)], -1)
                    for k in range(len(image_t))]).astype(np.uint8)
    names = ['joint8', 'joint3', 'joint1', 'joint7', 'joint6', 'joint2', 'joint5', 'joint4']
    with Writer(path, version=9) as writer:
        conns = {topic: writer.add_connection(topic, msgtype, typestore=ts) for topic, msgtype in (
            ('/joint_states', JointState.__msgtype__), ('/joint_ctrl_single', JointState.__msgtype__),
            ('/camera/color/image_raw', Image.__msgtype__))}
        msgs = []
        for t, qi, f in zip(joint_t, q, finger):
            value = {'joint7': f / 2, 'joint8': -f / 2, **{f'joint{j + 1}': qi[j] for j in range(6)}}
            msgs.append((t, '/joint_states', JointState(header=header(t), name=names,
                                                        position=np.array([value[n] for n in names]),
                                                        velocity=np.zeros(8), effort=np.zeros(0))))
        for t, c in zip(cmd_t, cmd):
            msgs.append((t, '/joint_ctrl_single', JointState(header=header(t), name=JOINTS, position=c,
                                                             velocity=np.zeros(0), effort=np.zeros(0))))
        for t, frame in zip(image_t, rgb):
            msgs.append((t, '/camera/color/image_raw', Image(
                header=header(t), height=30, width=40, encoding='bgr8', is_bigendian=0, step=120,
                data=np.ascontiguousarray(frame[..., ::-1]).reshape(-1))))
        for t, topic, msg in sorted(msgs, key=lambda m: m[0]):
            writer.write(conns[topic], int(round(t * 1e9)), ts.serialize_cdr(msg, msg.__msgtype__))
    return {'joint_t': joint_t, 'state': np.column_stack([q, finger]), 'cmd_t': cmd_t, 'cmd': cmd,
            'image_t': image_t, 'rgb': rgb}


def test_foreign_bag_exports_with_task_text_and_fps(tmp_path):
    truth = write_foreign_bag(tmp_path / 'bags' / 'piper_run')
    summary = export_lerobot(tmp_path / 'bags', tmp_path / 'out', task_text='pick up the red cube', fps=10,
                             progress=False)
    assert (summary['episodes'], summary['frames'], summary['tasks']) == (1, len(truth['image_t']),
                                                                          ['pick up the red cube'])
    found = check_lerobot_v3(tmp_path / 'out')
    assert found['info']['fps'] == 10 and found['episodes'][0]['tasks'] == ['pick up the red cube']
    frames = found['frames'][0]
    np.testing.assert_allclose(column(frames, 'action'), held(truth['cmd_t'], truth['cmd'], truth['image_t']))
    np.testing.assert_allclose(column(frames, 'observation.state'),
                               held(truth['joint_t'], truth['state'], truth['image_t']), atol=1e-6)
    decoded = found['videos'][('observation.images.color', 0)]
    assert np.abs(decoded.astype(int) - truth['rgb'].astype(int)).mean() < 8  # lossy h264, colours kept


def test_unusable_bags_and_episodes_are_skipped_with_one_warning_each(tmp_path):
    write_episode(tmp_path / 'bags' / 'good', synthetic_log(seed=1))
    no_cmd = synthetic_log(seed=2)
    no_cmd.cmd_times, no_cmd.cmd = np.zeros(0), np.zeros((0, 7))
    write_episode(tmp_path / 'bags' / 'no_commands', no_cmd)
    broken = tmp_path / 'bags' / 'broken'
    broken.mkdir()
    (broken / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    (broken / 'broken_0.db3').write_bytes(b'not a database')
    lines = []
    summary = export_lerobot(tmp_path / 'bags', tmp_path / 'out', progress=False, warn=lines.append)
    assert (summary['episodes'], summary['skipped']) == (1, 2)
    assert len(lines) == 2, lines
    assert any(str(broken) in line for line in lines)
    assert any('/joint_ctrl_single' in line for line in lines)
    check_lerobot_v3(tmp_path / 'out')


def run_cli(argv) -> int:
    parser = argparse.ArgumentParser(prog='rev bags')
    add_export_parser(parser.add_subparsers(dest='command', required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_exit_codes(tmp_path, capsys):
    write_episode(tmp_path / 'bags' / 'ep0', synthetic_log(seed=0))
    assert run_cli(['export-lerobot', str(tmp_path / 'bags'), str(tmp_path / 'out'), '--task-text', 'lift it']) == 0
    assert 'exported 1 episode(s)' in capsys.readouterr().out
    assert run_cli(['export-lerobot', str(tmp_path / 'bags'), str(tmp_path / 'out')]) == 2  # OUT holds a dataset
    assert 'not an empty directory' in capsys.readouterr().out
    (tmp_path / 'bags' / 'junk').mkdir()
    (tmp_path / 'bags' / 'junk' / 'metadata.yaml').write_text('not: a bag\n')
    assert run_cli(['export-lerobot', str(tmp_path / 'bags'), str(tmp_path / 'out2')]) == 1
    assert run_cli(['export-lerobot', str(tmp_path / 'bags' / 'junk'), str(tmp_path / 'out3')]) == 2
    assert not (tmp_path / 'out3').exists()
    assert run_cli(['export-lerobot', str(tmp_path / 'nowhere'), str(tmp_path / 'out4')]) == 2
