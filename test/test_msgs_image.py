"""Image <-> numpy: every encoding, padded rows, foreign byte order, and each error path;
CompressedImage colour (jpeg / png, as compressed_image_transport writes it) and depth in metres."""
import sys

import numpy as np
import pytest
from sensor_msgs.msg import Image

from rev_msgs_py.errors import ImageFormatError, MessageError
from rev_msgs_py.image import (compressed_to_rgb, depth_to_metres, image_to_numpy, numpy_to_image, rgb_to_compressed,
                               to_rgb)

RNG = np.random.default_rng(0)
H, W = 5, 7


def sample(encoding):
    """A random array of the shape and dtype the encoding needs."""
    if encoding in ('rgb8', 'bgr8'):
        return RNG.integers(0, 256, (H, W, 3), dtype=np.uint8)
    if encoding == 'mono8':
        return RNG.integers(0, 256, (H, W), dtype=np.uint8)
    if encoding == '16UC1':
        return RNG.integers(0, 65536, (H, W), dtype=np.uint16)
    return RNG.uniform(0.1, 3.0, (H, W)).astype(np.float32)


def hand_built(array, encoding, pad=0, bigendian=False):
    """An Image assembled byte by byte, independent of numpy_to_image."""
    order = '>' if bigendian else '<'
    wire = array.astype(array.dtype.newbyteorder(order))
    rows = [wire[r].tobytes() + b'\xab' * pad for r in range(array.shape[0])]
    return Image(height=array.shape[0], width=array.shape[1], encoding=encoding,
                 is_bigendian=int(bigendian), step=len(rows[0]), data=b''.join(rows))


@pytest.mark.parametrize('encoding', ['rgb8', 'bgr8', 'mono8', '32FC1', '16UC1'])
def test_roundtrip_every_encoding(encoding):
    array = sample(encoding)
    msg = numpy_to_image(array, encoding, frame_id='cam', stamp=2.25)
    assert msg.step == W * array.itemsize * (3 if array.ndim == 3 else 1)
    assert len(msg.data) == msg.step * H
    assert msg.header.frame_id == 'cam' and msg.header.stamp.sec == 2 and msg.header.stamp.nanosec == 250_000_000
    back = image_to_numpy(msg)
    assert back.dtype == array.dtype and back.shape == array.shape
    np.testing.assert_array_equal(back, array)


@pytest.mark.parametrize('encoding', ['rgb8', 'mono8', '32FC1', '16UC1'])
@pytest.mark.parametrize('pad', [1, 3, 8])
def test_padded_step_is_honoured(encoding, pad):
    array = sample(encoding)
    msg = hand_built(array, encoding, pad=pad)
    assert msg.step > W * array.itemsize * (3 if array.ndim == 3 else 1)
    np.testing.assert_array_equal(image_to_numpy(msg), array)


@pytest.mark.parametrize('encoding', ['32FC1', '16UC1'])
@pytest.mark.parametrize('pad', [0, 4])
def test_big_endian_is_byte_swapped(encoding, pad):
    array = sample(encoding)
    msg = hand_built(array, encoding, pad=pad, bigendian=True)
    if sys.byteorder == 'little':  # the wire bytes really differ from the native layout
        assert bytes(msg.data[:array.itemsize]) != array[0, 0].tobytes()
    out = image_to_numpy(msg)
    assert out.dtype.isnative
    np.testing.assert_array_equal(out, array)


def test_little_endian_hand_built_32fc1():
    depth = np.array([[0.5, 1.25], [2.0, np.float32(3.5)]], dtype=np.float32)
    np.testing.assert_array_equal(image_to_numpy(hand_built(depth, '32FC1')), depth)


def test_decoded_array_is_writable_copy():
    array = sample('rgb8')
    msg = numpy_to_image(array, 'rgb8')
    out = image_to_numpy(msg)
    out[...] = 0  # must not write through to the message
    np.testing.assert_array_equal(image_to_numpy(msg), array)


def test_to_rgb_handles_bgr_rgb_mono():
    rgb = sample('rgb8')
    np.testing.assert_array_equal(to_rgb(numpy_to_image(rgb, 'rgb8')), rgb)
    np.testing.assert_array_equal(to_rgb(numpy_to_image(rgb[..., ::-1], 'bgr8')), rgb)
    grey = sample('mono8')
    out = to_rgb(numpy_to_image(grey, 'mono8'))
    assert out.shape == (H, W, 3)
    for c in range(3):
        np.testing.assert_array_equal(out[..., c], grey)
    with pytest.raises(ImageFormatError, match='32FC1'):
        to_rgb(numpy_to_image(sample('32FC1'), '32FC1'))


def test_unsupported_encoding_is_rejected():
    msg = Image(height=1, width=1, encoding='yuv422', step=2, data=b'\x00\x00')
    with pytest.raises(ImageFormatError, match='yuv422'):
        image_to_numpy(msg)
    with pytest.raises(ImageFormatError, match='bayer'):
        numpy_to_image(np.zeros((2, 2), np.uint8), 'bayer_rggb8')


def test_data_length_mismatch_is_rejected():
    msg = numpy_to_image(sample('rgb8'), 'rgb8')
    msg.data = bytes(msg.data)[:-1]
    with pytest.raises(ImageFormatError, match=r'expected step\*height'):
        image_to_numpy(msg)


def test_step_smaller_than_row_is_rejected():
    msg = numpy_to_image(sample('16UC1'), '16UC1')
    msg.step = W * 2 - 1
    msg.data = b'\x00' * (msg.step * H)
    with pytest.raises(ImageFormatError, match='step=13'):
        image_to_numpy(msg)


def test_empty_image_is_rejected():
    with pytest.raises(ImageFormatError, match='empty'):
        image_to_numpy(Image(height=0, width=0, encoding='rgb8', step=0, data=b''))


def test_wrong_array_shape_is_rejected():
    with pytest.raises(ImageFormatError, match=r'\(H, W, 3\)'):
        numpy_to_image(np.zeros((4, 4), np.uint8), 'rgb8')
    with pytest.raises(ImageFormatError, match=r'\(H, W\)'):
        numpy_to_image(np.zeros((4, 4, 3), np.float32), '32FC1')


def test_out_of_range_integers_are_rejected():
    with pytest.raises(ImageFormatError, match='uint8'):
        numpy_to_image(np.full((2, 2), 300), 'mono8')


def test_errors_are_value_errors():
    assert issubclass(ImageFormatError, MessageError) and issubclass(MessageError, ValueError)


def smooth_rgb(h=48, w=64):
    """A smooth colour image (jpeg keeps it within a few levels)."""
    vv, uu = np.mgrid[0:h, 0:w]
    return np.stack([4 * uu, 5 * vv, 255 - 2 * uu], axis=-1).clip(0, 255).astype(np.uint8)


def test_png_round_trip_is_exact_and_channel_order_follows_the_format():
    import cv2
    rgb = sample('rgb8')
    msg = rgb_to_compressed(rgb, 'png', frame_id='cam', stamp=1.5)
    assert msg.format == 'rgb8; png compressed bgr8' and msg.header.frame_id == 'cam'
    np.testing.assert_array_equal(compressed_to_rgb(msg.format, msg.data), rgb)
    bgr_bytes = cv2.imencode('.png', np.ascontiguousarray(rgb[..., ::-1]))[1].tobytes()
    for fmt in ('bgr8; png compressed bgr8', 'png', 'rgb8; png compressed bgr8'):
        np.testing.assert_array_equal(compressed_to_rgb(fmt, bgr_bytes), rgb)
    rgb_bytes = cv2.imencode('.png', rgb)[1].tobytes()  # written in RGB order and labelled so
    np.testing.assert_array_equal(compressed_to_rgb('rgb8; png compressed rgb8', rgb_bytes), rgb)


def test_jpeg_decodes_close_to_the_original():
    rgb = smooth_rgb()
    msg = rgb_to_compressed(rgb, 'jpeg')
    assert msg.format == 'rgb8; jpeg compressed bgr8'
    out = compressed_to_rgb(msg.format, bytes(msg.data))
    assert out.shape == rgb.shape and out.dtype == np.uint8
    assert np.abs(out.astype(int) - rgb).mean() < 2.0
    assert np.abs(compressed_to_rgb('jpeg', msg.data).astype(int) - rgb).mean() < 2.0


def test_mono_and_16_bit_png_become_rgb():
    import cv2
    grey = sample('mono8')
    out = compressed_to_rgb('mono8; png compressed ', cv2.imencode('.png', grey)[1].tobytes())
    assert out.shape == (H, W, 3) and all(np.array_equal(out[..., c], grey) for c in range(3))
    deep = (grey.astype(np.uint16) * 257)[..., None].repeat(3, axis=2)
    out = compressed_to_rgb('bgr16; png compressed bgr16', cv2.imencode('.png', deep)[1].tobytes())
    np.testing.assert_array_equal(out, np.repeat(grey[..., None], 3, axis=2))


@pytest.mark.parametrize('fmt, data, match', [('rgb8; jpeg compressed bgr8', b'', 'no data'),
                                               ('rgb8; jpeg compressed bgr8', b'not a jpeg', 'could not be decoded'),
                                               ('16UC1; compressedDepth png', b'\x00' * 20, 'depth transport')])
def test_undecodable_compressed_images_are_rejected(fmt, data, match):
    with pytest.raises(ImageFormatError, match=match):
        compressed_to_rgb(fmt, data)


def test_depth_in_millimetres_becomes_metres_with_nan_holes():
    mm = np.array([[0, 1000], [1234, 65535]], dtype=np.uint16)
    m = depth_to_metres(image_to_numpy(numpy_to_image(mm, '16UC1')), '16UC1')
    assert m.dtype == np.float32 and np.isnan(m[0, 0])
    np.testing.assert_allclose(m[[0, 1, 1], [1, 0, 1]], [1.0, 1.234, 65.535], rtol=1e-6)
    depth = sample('32FC1')
    np.testing.assert_array_equal(depth_to_metres(depth, '32FC1'), depth)
    with pytest.raises(ImageFormatError, match='16UC1'):
        depth_to_metres(sample('mono8'), 'mono8')
    with pytest.raises(ImageFormatError):
        depth_to_metres(sample('rgb8'), '32FC1')


def test_millimetres_round_trip_and_invalid_depths_become_zero():
    from rev_msgs_py.image import metres_to_millimetres
    m = np.array([[0.8, 1.2341], [np.nan, 70.0], [-1.0, np.inf]], dtype=np.float32)
    mm = metres_to_millimetres(m)
    assert mm.dtype == np.uint16
    np.testing.assert_array_equal(mm, [[800, 1234], [0, 0], [0, 0]])
    back = depth_to_metres(mm, '16UC1')
    np.testing.assert_allclose(back[0], [0.8, 1.234], rtol=1e-6)
    assert np.isnan(back[1:]).all()
