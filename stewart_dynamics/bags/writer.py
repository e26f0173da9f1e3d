"""
Writing bags atomically: a rosbag2 directory, or a bare MCAP file when the path ends in ``.mcap``.

Messages are CDR-encoded with the encoders of ``mcap_ros2`` from the schemas of
:mod:`~stewart_dynamics.bags.schemas`, embedded in the file; a directory bag gets a rosbag2
``metadata.yaml`` (format version 9, as ROS 2 Jazzy writes it), so that ``ros2 bag``, ``rosbags``
and ``mcap_ros2`` read it. Everything goes to a temporary sibling first and is renamed into place
by :meth:`BagWriter.close`; on error nothing is left behind and an existing bag is untouched.
"""

from __future__ import annotations

import copy
from pathlib import Path
import shutil
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.bags.base import PathLike
from stewart_dynamics.bags.schemas import message_definition, OFFERED_QOS
from stewart_dynamics.paths import checked_output_dir, replace_path, temporary_sibling

__all__ = ['BagWriter']


class BagWriter:
    """
    Write a bag atomically: a rosbag2 directory, or a bare MCAP file if ``path`` ends in ``.mcap``.

    ``topics`` maps absolute topic names to ROS 2 types (:data:`MSGDEFS`, or
    any type of rosbags' Jazzy store); every topic gets
    a channel and a metadata.yaml entry even if no message is written to it. Use as a context
    manager: on a clean exit the temporary output is renamed to ``path`` (replacing an existing bag
    there), on an exception it is deleted. Messages are dicts (or objects) with the message's
    fields; ``log_time`` in ns (>= 0).
    """

    def __init__(self, path: PathLike, topics: Mapping[str, str], *, compress: bool = True):
        import yaml
        from mcap.writer import CompressionType, Writer

        # mcap_ros2's own Writer cannot attach channel metadata; rosbag2 (and rosbags, which
        # matches the QoS of metadata.yaml against it) needs ``offered_qos_profiles`` there. So:
        # the plain mcap writer, with the CDR encoders mcap_ros2.writer.Writer itself uses.
        from mcap_ros2 import __version__ as mcap_ros2_version
        from mcap_ros2._dynamic import serialize_dynamic

        self.path = Path(path)
        self.bare = self.path.suffix == '.mcap'
        checked_output_dir(self.path)
        definitions = {}
        for msgtype in topics.values():
            try:
                definitions[msgtype] = message_definition(msgtype)
            except KeyError:
                raise ValueError(f'no message definition for {msgtype}') from None
        self.topics = dict(topics)
        self._hashes = {t: d[1] for t, d in definitions.items()}
        self._tmp = temporary_sibling(self.path, directory=True)
        try:
            self._mcap_name = self.path.name if self.bare else f'{self.path.name}_0.mcap'
            self._fh = open(self._tmp / self._mcap_name, 'wb')
            self._writer = Writer(
                self._fh, compression=CompressionType.ZSTD if compress else CompressionType.NONE
            )
            self._writer.start(
                profile='ros2',
                library=f'stewart_dynamics.bags (mcap-ros2-support {mcap_ros2_version})',
            )
        except BaseException:
            shutil.rmtree(self._tmp, ignore_errors=True)
            raise
        qos_text = yaml.safe_dump(OFFERED_QOS, sort_keys=False)
        self._channels: Dict[str, int] = {}
        self._encoders: Dict[str, Any] = {}
        schema_ids: Dict[str, int] = {}
        for topic, msgtype in self.topics.items():
            if msgtype not in schema_ids:
                text = definitions[msgtype][0]
                schema_ids[msgtype] = self._writer.register_schema(
                    msgtype, 'ros2msg', text.encode()
                )
                self._encoders[msgtype] = serialize_dynamic(msgtype, text)[msgtype]
            self._channels[topic] = self._writer.register_channel(
                topic=topic,
                message_encoding='cdr',
                schema_id=schema_ids[msgtype],
                metadata={
                    'offered_qos_profiles': qos_text,
                    'topic_type_hash': definitions[msgtype][1],
                },
            )
        self._counts = {t: 0 for t in self.topics}
        self._t_min: Optional[int] = None
        self._t_max: Optional[int] = None
        self._done = False

    def write(self, topic: str, log_time: int, msg: Any) -> None:
        """Encode and write one message of ``topic`` at ``log_time`` [ns]."""
        self.write_raw(topic, log_time, self._encoders[self.topics[topic]](msg))

    def write_raw(self, topic: str, log_time: int, data: bytes) -> None:
        """Write one already CDR-serialised message (e.g. as received from DDS) of ``topic``."""
        log_time = int(log_time)
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=log_time,
            data=bytes(data),
            publish_time=log_time,
            sequence=self._counts[topic],
        )
        self._counts[topic] += 1
        self._t_min = log_time if self._t_min is None else min(self._t_min, log_time)
        self._t_max = log_time if self._t_max is None else max(self._t_max, log_time)

    def write_batch(self, topic: str, log_times: Any, payloads: Sequence[bytes]) -> None:
        """
        Write N already serialised messages of ``topic`` (e.g. from the vectorised codec).

        ``log_times`` (N,) int [ns] (also the publish times). The MCAP writer streams: chunks go to
        disk as they fill, so memory stays bounded whatever the bag length.
        """
        self.write_rows(log_times, [(topic, payloads)])

    def write_rows(
        self, log_times: Any, columns: Sequence[Tuple[str, Sequence[bytes]]]
    ) -> None:
        """
        Write N rows of already serialised messages: row k is one message of each column.

        ``log_times`` (N,) int [ns] (also the publish times); ``columns``: ``(topic, N
        payloads)`` pairs, written in this order within a row (e.g. a JointState and an effort
        command per setpoint, as the node publishes them).
        """
        times = np.asarray(log_times, dtype=np.int64).reshape(-1)
        n = times.shape[0]
        for topic, payloads in columns:
            if len(payloads) != n:
                raise ValueError(f'{n} log times for {len(payloads)} payloads of {topic}')
        if n == 0 or not columns:
            return
        add = self._writer.add_message
        ids = [self._channels[t] for t, _ in columns]
        seqs = [self._counts[t] for t, _ in columns]
        tl = times.tolist()
        if len(columns) == 1:
            (cid,), (seq,), ((_, data),) = ids, seqs, columns
            for k, (t, d) in enumerate(zip(tl, data), seq):
                add(cid, t, d, t, k)
        elif len(columns) == 2 and seqs[0] == seqs[1]:  # the replay's rows, unrolled
            (c0, c1), ((_, d0), (_, d1)) = ids, columns
            for k, (t, a, b) in enumerate(zip(tl, d0, d1), seqs[0]):
                add(c0, t, a, t, k)  # channel, log time, data, publish time, sequence
                add(c1, t, b, t, k)
        else:
            for k, row in enumerate(zip(*(d for _, d in columns))):
                t = tl[k]
                for cid, seq, d in zip(ids, seqs, row):
                    add(cid, t, d, t, seq + k)  # channel, log time, data, publish time, sequence
        for topic, _ in columns:
            self._counts[topic] += n
        lo, hi = int(times.min()), int(times.max())
        self._t_min = lo if self._t_min is None else min(self._t_min, lo)
        self._t_max = hi if self._t_max is None else max(self._t_max, hi)

    def _metadata(self) -> dict:
        n = sum(self._counts.values())
        start = self._t_min or 0
        duration = (self._t_max - self._t_min) if n else 0
        return {
            'rosbag2_bagfile_information': {
                'version': 9,
                'storage_identifier': 'mcap',
                'duration': {'nanoseconds': duration},
                'starting_time': {'nanoseconds_since_epoch': start},
                'message_count': n,
                'topics_with_message_count': [
                    {
                        'topic_metadata': {
                            'name': t,
                            'type': ty,
                            'serialization_format': 'cdr',
                            'offered_qos_profiles': copy.deepcopy(OFFERED_QOS),
                            'type_description_hash': self._hashes[ty],
                        },
                        'message_count': self._counts[t],
                    }
                    for t, ty in self.topics.items()
                ],
                'compression_format': '',
                'compression_mode': '',
                'relative_file_paths': [self._mcap_name],
                'files': [
                    {
                        'path': self._mcap_name,
                        'starting_time': {'nanoseconds_since_epoch': start},
                        'duration': {'nanoseconds': duration},
                        'message_count': n,
                    }
                ],
                'custom_data': {'writer': 'stewart_dynamics.bags'},
                'ros_distro': 'jazzy',
            }
        }

    def close(self) -> Path:
        """Finish the MCAP file, write metadata.yaml (directory bags), move the bag into place."""
        if self._done:
            return self.path
        try:
            return self._finish_and_move()
        except BaseException:
            self.abort()  # no temporary and no partial output left behind
            raise

    def _finish_and_move(self) -> Path:
        import yaml

        self._writer.finish()
        self._fh.close()
        if not self.bare:
            (self._tmp / 'metadata.yaml').write_text(
                yaml.safe_dump(self._metadata(), sort_keys=False)
            )
        replace_path(self._tmp / self._mcap_name if self.bare else self._tmp, self.path)
        if self.bare:
            shutil.rmtree(self._tmp, ignore_errors=True)
        self._done = True
        return self.path

    def abort(self) -> None:
        """Discard everything written; ``path`` is left untouched."""
        if self._done:
            return
        try:
            self._fh.close()
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._done = True

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    @property
    def counts(self) -> Dict[str, int]:
        """Messages written so far, per topic."""
        return dict(self._counts)
