"""End to end over real DDS with a RealSense-like camera: `rev eval --ros` runs sim_bridge_node
(640 x 480 colour, jpeg CompressedImage on <topic>/compressed, 16UC1 mm depth), ik_node and
policy_node (the bundled 128 px rgb checkpoint, `image_transport: compressed`, accepting only
640 x 480 frames) through one pick_place episode with a via point, which must succeed."""
import json
import subprocess
import sys

import pytest

from rev_ros.paths import checkpoint_path

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SIM = ('camera_width:=640', 'camera_height:=480', 'camera_hz:=10.0', 'color_compression:=jpeg',
       'depth_encoding:=16UC1', 'render_process:=true')
POLICY = ('image_transport:=compressed', 'camera_width:=640', 'camera_height:=480')


def test_pick_place_succeeds_on_a_realsense_like_compressed_stream(tmp_path):
    ckpt = checkpoint_path('pick_place')
    assert (ckpt / 'config.json').is_file(), 'bundled checkpoint missing'
    out = tmp_path / 'eval'
    cmd = [sys.executable, '-m', 'rev_ros.cli.main', 'eval', '--ros', '--checkpoint', str(ckpt), '--episodes', '1',
           '--settings', 'via', '--methods', 'rev', '--out', str(out)]
    cmd += [a for p in SIM for a in ('--sim-param', p)] + [a for p in POLICY for a in ('--policy-param', p)]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=400)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    episode = json.loads((out / 'results.json').read_text())['episodes'][0]
    assert episode['task_success'], episode
    assert episode['min_distance_m'] is not None and episode['min_distance_m'] <= 0.05, episode
