"""sensor_msgs/Image and CompressedImage <-> numpy for the encodings the system uses.

| encoding | array | dtype |
|---|---|---|
| rgb8, bgr8 | (H, W, 3) | uint8 |
| mono8 | (H, W) | uint8 |
| 32FC1 | (H, W) | float32 (depth in m) |
| 16UC1 | (H, W) | uint16 (depth in mm) |

Row padding (`step` > width * bytes per pixel) and `is_bigendian` are honoured on input.
CompressedImage (jpeg / png, as compressed_image_transport writes it: format
"<encoding>; <jpeg|png> compressed <bgr8|rgb8>", or a bare "jpeg" / "png") is decoded with OpenCV;
`depth_to_metres` turns either depth encoding into float32 metres.
"""
import sys

import numpy as np
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import Header

from rev_msgs_py.errors import ImageFormatError
from rev_msgs_py.time import as_stamp

# encoding -> (dtype, channels)
ENCODINGS = {
    'rgb8': (np.dtype(np.uint8), 3),
    'bgr8': (np.dtype(np.uint8), 3),
    'mono8': (np.dtype(np.uint8), 1),
    '32FC1': (np.dtype(np.float32), 1),
    '16UC1': (np.dtype(np.uint16), 1),
}
MACHINE_IS_BIGENDIAN = sys.byteorder == 'big'


def _format(encoding: str):
    try:
        return ENCODINGS[encoding]
    except KeyError:
        raise ImageFormatError(
            f'unsupported image encoding {encoding!r}; supported: {sorted(ENCODINGS)}') from None


def _check_layout(msg: Image, pixel_bytes: int) -> None:
    row_bytes = msg.width * pixel_bytes
    if msg.height == 0 or msg.width == 0:
        raise ImageFormatError(f'image is empty: height={msg.height}, width={msg.width}')
    if msg.step < row_bytes:
        raise ImageFormatError(
            f'image step={msg.step} is smaller than width*bytes_per_pixel='
            f'{msg.width}*{pixel_bytes}={row_bytes} (encoding {msg.encoding!r})')
    if len(msg.data) != msg.step * msg.height:
        raise ImageFormatError(
            f'image data has {len(msg.data)} bytes, expected step*height='
            f'{msg.step}*{msg.height}={msg.step * msg.height}')


def image_to_numpy(msg: Image) -> np.ndarray:
    """Decode an Image into a numpy array (a copy, safe to modify).

    Args:
        msg: sensor_msgs/Image with one of the ENCODINGS.

    Returns:
        (H, W, 3) uint8 for rgb8/bgr8 (channel order kept), (H, W) uint8 / float32 / uint16
        for mono8 / 32FC1 / 16UC1, in native byte order.

    Raises:
        ImageFormatError: unsupported encoding, empty image, step too small or data length
            different from step * height.
    """
    dtype, channels = _format(msg.encoding)
    pixel_bytes = dtype.itemsize * channels
    _check_layout(msg, pixel_bytes)
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.step)
    rows = raw[:, :msg.width * pixel_bytes]  # drop row padding
    wire = dtype.newbyteorder('>' if msg.is_bigendian else '<')
    pixels = np.ascontiguousarray(rows).view(wire).astype(dtype, copy=True)  # native order
    shape = (msg.height, msg.width, channels) if channels > 1 else (msg.height, msg.width)
    return pixels.reshape(shape)


def numpy_to_image(array: np.ndarray, encoding: str, frame_id: str = '', stamp=None) -> Image:
    """Encode a numpy array as an unpadded Image in the machine's byte order.

    Args:
        array: (H, W, 3) for rgb8/bgr8, (H, W) for mono8/32FC1/16UC1; converted to the
            encoding's dtype (float depth is cast to float32, integers must fit).
        encoding: one of ENCODINGS.
        frame_id: header frame, e.g. 'camera_color_optical_frame'.
        stamp: None, float seconds or builtin_interfaces/Time.

    Returns:
        sensor_msgs/Image with step = W * bytes_per_pixel.

    Raises:
        ImageFormatError: unsupported encoding, wrong shape, or integer values out of range.
    """
    dtype, channels = _format(encoding)
    array = np.asarray(array)
    expected_ndim = 3 if channels > 1 else 2
    if array.ndim != expected_ndim or (channels > 1 and array.shape[2] != channels):
        want = '(H, W, 3)' if channels > 1 else '(H, W)'
        raise ImageFormatError(f'encoding {encoding!r} needs an array of shape {want}, got {array.shape}')
    if dtype.kind == 'u' and array.dtype != dtype:
        info = np.iinfo(dtype)
        if array.size and (array.min() < info.min or array.max() > info.max):
            raise ImageFormatError(
                f'values {array.min()}..{array.max()} do not fit {dtype} for encoding {encoding!r}')
    data = np.ascontiguousarray(array, dtype=dtype)
    height, width = data.shape[:2]
    msg = Image(header=Header(frame_id=frame_id, stamp=as_stamp(stamp)))
    msg.height, msg.width, msg.encoding = height, width, encoding
    msg.is_bigendian = int(MACHINE_IS_BIGENDIAN)
    msg.step = width * dtype.itemsize * channels
    msg.data = data.tobytes()
    return msg


def to_rgb(msg: Image) -> np.ndarray:
    """Decode a colour or grey image as (H, W, 3) uint8 RGB.

    Args:
        msg: sensor_msgs/Image in rgb8, bgr8 or mono8.

    Returns:
        (H, W, 3) uint8 array in RGB channel order.

    Raises:
        ImageFormatError: for any other encoding or a malformed image.
    """
    if msg.encoding not in ('rgb8', 'bgr8', 'mono8'):
        raise ImageFormatError(
            f'cannot convert encoding {msg.encoding!r} to rgb; expected rgb8, bgr8 or mono8')
    pixels = image_to_numpy(msg)
    if msg.encoding == 'bgr8':
        return np.ascontiguousarray(pixels[..., ::-1])
    if msg.encoding == 'mono8':
        return np.repeat(pixels[..., None], 3, axis=2)
    return pixels


COMPRESSIONS = ('jpeg', 'png')
JPEG_QUALITY = 95  # compressed_image_transport's default
# 16UC1 depth of a RealSense (and of depthimage_to_* conventions): mm, 0 = no reading
DEPTH_ENCODINGS = ('32FC1', '16UC1')


def compressed_to_rgb(format: str, data) -> np.ndarray:
    """Decode a CompressedImage colour (or grey) frame as (H, W, 3) uint8 RGB.

    OpenCV decodes to BGR; compressed_image_transport says so in the format ("... compressed
    bgr8"), while "... compressed rgb8" means the bytes were written in RGB order. A format
    without ';' (e.g. "jpeg") is BGR, as in the old transport. Mono becomes three equal channels,
    16-bit png is scaled to 8 bits, an alpha channel is dropped.

    Args:
        format: CompressedImage.format.
        data: CompressedImage.data (bytes-like).

    Returns:
        (H, W, 3) uint8 array in RGB channel order.

    Raises:
        ImageFormatError: compressedDepth, empty or undecodable data.
    """
    import cv2
    if 'compresseddepth' in format.lower():
        raise ImageFormatError(f'compressed image format {format!r} is a depth transport, not a colour image')
    buf = np.frombuffer(memoryview(data), dtype=np.uint8)
    if buf.size == 0:
        raise ImageFormatError(f'compressed image ({format!r}) has no data')
    try:
        pixels = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    except cv2.error as err:
        raise ImageFormatError(f'compressed image ({format!r}) could not be decoded: {err}') from None
    if pixels is None or pixels.size == 0:
        raise ImageFormatError(f'compressed image ({format!r}, {buf.size} bytes) could not be decoded')
    if pixels.dtype == np.uint16:
        pixels = (pixels // 257).astype(np.uint8)
    if pixels.dtype != np.uint8:
        raise ImageFormatError(f'compressed image ({format!r}) decodes to {pixels.dtype}, expected 8 or 16 bit')
    if pixels.ndim == 2:
        return np.repeat(pixels[..., None], 3, axis=2)
    pixels = pixels[..., :3]  # BGRA -> BGR
    written_as = format.split(';', 1)[1] if ';' in format else ''
    return np.ascontiguousarray(pixels if 'compressed rgb' in written_as else pixels[..., ::-1])


def rgb_to_compressed(rgb: np.ndarray, compression: str = 'jpeg', frame_id: str = '', stamp=None,
                      jpeg_quality: int = JPEG_QUALITY) -> CompressedImage:
    """Encode an RGB frame as compressed_image_transport does for an rgb8 image.

    Args:
        rgb: (H, W, 3) uint8 RGB.
        compression: 'jpeg' or 'png'.
        frame_id: header frame.
        stamp: None, float seconds or builtin_interfaces/Time.
        jpeg_quality: 1..100.

    Returns:
        CompressedImage with format "rgb8; <compression> compressed bgr8".
    """
    import cv2
    if compression not in COMPRESSIONS:
        raise ImageFormatError(f'compression must be one of {COMPRESSIONS}, got {compression!r}')
    bgr = np.ascontiguousarray(np.asarray(rgb, dtype=np.uint8)[..., ::-1])
    params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if compression == 'jpeg' else []
    ok, encoded = cv2.imencode('.jpg' if compression == 'jpeg' else '.png', bgr, params)
    if not ok:
        raise ImageFormatError(f'could not encode a {bgr.shape} image as {compression}')
    msg = CompressedImage(header=Header(frame_id=frame_id, stamp=as_stamp(stamp)))
    msg.format = f'rgb8; {compression} compressed bgr8'
    msg.data = encoded.tobytes()
    return msg


def depth_to_metres(array: np.ndarray, encoding: str) -> np.ndarray:
    """A depth image as float32 metres.

    Args:
        array: (H, W) depth as image_to_numpy returns it.
        encoding: '32FC1' (m, returned as is) or '16UC1' (mm; 0 = no reading, becomes NaN, which
            rev_core.pointcloud and the click lookup treat as no return).

    Returns:
        (H, W) float32, m.

    Raises:
        ImageFormatError: another encoding or not a single-channel image.
    """
    array = np.asarray(array)
    if encoding not in DEPTH_ENCODINGS or array.ndim != 2:
        raise ImageFormatError(f'depth must be a single-channel 32FC1 (m) or 16UC1 (mm) image, '
                               f'got {encoding!r} {array.shape}')
    if encoding == '32FC1':
        return array.astype(np.float32, copy=False)
    metres = array.astype(np.float32) / 1000.0
    metres[array == 0] = np.nan
    return metres


def metres_to_millimetres(depth: np.ndarray) -> np.ndarray:
    """float depth (m) as 16UC1 millimetres, the inverse of depth_to_metres: NaN, inf, <= 0 and
    depths beyond 65.535 m become 0 (no reading).

    Args:
        depth: (H, W) m.

    Returns:
        (H, W) uint16, mm.
    """
    d = np.asarray(depth, dtype=np.float64)
    with np.errstate(invalid='ignore'):
        mm = np.where(np.isfinite(d) & (d > 0), np.round(d * 1000.0), 0.0)
    return np.where(mm > np.iinfo(np.uint16).max, 0, mm).astype(np.uint16)
