"""`BagWriter`: a rosbags rosbag2 writer that stays readable if the process dies.

rosbags' Writer writes metadata.yaml only on close, and its sqlite3 storage keeps one
transaction open for the whole bag, so a killed process would leave an unreadable bag.
`flush()` commits the sqlite3 transaction and (re)writes metadata.yaml atomically with the
counts so far; the recorder calls it periodically. A killed recorder therefore leaves a bag
with every message up to the last flush and a metadata.yaml listing every topic (counts may be
stale, which rosbags' reader tolerates). MCAP storage writes its index only on close: after a
kill, `flush()` has left complete chunks that `read_episode(..., recover=True)` salvages
(`rev_ros.bags.mcap_recovery`); plain readers need sqlite3 or a clean close.
"""
import json
from io import StringIO
from pathlib import Path

from rosbags.interfaces import ConnectionExtRosbag2
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9
from ruamel.yaml import YAML

from rev_ros.bags import layout
from rev_ros.bags.messages import typestore

PLUGINS = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
SQLITE_CACHE_KIB = 262144  # page cache large enough that a transaction never spills to the file


class BagWriter:
    """Writes one episode bag with the layout's topics.

    Args:
        bag_dir: directory to create (must not exist).
        storage: 'mcap' or 'sqlite3'.
        topics: topic -> message type of the connections to create, in order.
        custom_data: str -> str entries for the metadata custom_data.
        compress: zstd-compress the MCAP chunks (MCAP only; readers decompress transparently).
    """

    def __init__(self, bag_dir, storage: str, topics: dict, custom_data: dict | None = None,
                 compress: bool = False):
        if storage not in PLUGINS:
            raise ValueError(f'storage must be one of {sorted(PLUGINS)}, got {storage!r}')
        if compress and storage != 'mcap':
            raise ValueError('compression is supported for mcap storage only')
        self.path = Path(bag_dir)
        self.storage = storage
        self._writer = Writer(self.path, version=layout.ROSBAG2_VERSION, storage_plugin=PLUGINS[storage])
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        self._writer.open()
        if storage == 'sqlite3':
            self._writer.storage.conn.execute(f'PRAGMA cache_size=-{SQLITE_CACHE_KIB}')
        self._connections = {
            topic: self._writer.add_connection(topic, msgtype, typestore=typestore())
            for topic, msgtype in topics.items()}
        self.flush()

    def set_custom_data(self, key: str, value) -> None:
        """Set a custom_data entry; non-string values are stored as JSON."""
        self._writer.set_custom_data(key, value if isinstance(value, str) else json.dumps(value))

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        """Append one CDR-serialised message to `topic` at log time `log_time_ns`."""
        self._writer.write(self._connections[topic], int(log_time_ns), data)

    def count(self, topic: str) -> int:
        """Messages written to `topic` so far."""
        return self._writer.counts[self._connections[topic].id]

    def flush(self) -> None:
        """Make everything written so far durable and describe it in metadata.yaml."""
        storage = self._writer.storage
        if self.storage == 'sqlite3':
            storage.conn.commit()
        elif storage.chunk.msgs:  # mcap: write the pending chunk so a salvage scan finds it
            storage.close_chunk()
            storage.bio.flush()
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(self._metadata_text(), 'utf8')
        tmp.replace(self.path / 'metadata.yaml')

    def close(self) -> None:
        """Finish the bag (index, final metadata.yaml)."""
        self._writer.close()

    def _metadata_text(self) -> str:
        w = self._writer
        count = sum(w.counts.values())
        start = w.min_timestamp if count else 0
        duration = max(0, w.max_timestamp - w.min_timestamp) if count else 0
        topics = [{
            'topic_metadata': {
                'name': c.topic, 'type': c.msgtype,
                'serialization_format': c.ext.serialization_format,
                'offered_qos_profiles': dump_qos_v9(c.ext.offered_qos_profiles),
                'type_description_hash': c.digest},
            'message_count': w.counts[c.id]}
            for c in w.connections if isinstance(c.ext, ConnectionExtRosbag2)]
        name = w.storage.path.name
        info = {
            'version': w.version, 'storage_identifier': self.storage,
            'relative_file_paths': [name], 'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start}, 'message_count': count,
            'topics_with_message_count': topics, 'compression_format': '', 'compression_mode': '',
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': dict(w.custom_data) or None, 'ros_distro': 'rosbags'}
        yaml = YAML(typ='safe')
        yaml.default_flow_style = False
        out = StringIO()
        yaml.dump({'rosbag2_bagfile_information': info}, out)
        return out.getvalue()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self._writer.abort()
        return False
