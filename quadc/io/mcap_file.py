"""An MCAP file written in bulk: the bytes of ``mcap.writer.Writer``, without its per-message cost.

``mcap.writer.Writer`` builds every message record through a few dozen Python calls; a table
has three messages per sample, so writing a long course spent seconds there. This writer takes
the messages as a batch and assembles their records with one ``struct.pack`` each. It writes
exactly what ``Writer`` writes with the settings quadc uses — zstd chunks of at most
``chunk_size`` bytes (a chunk closes after the message that takes it past the size), every
index, schemas and channels repeated in the summary, statistics, summary offsets and summary
CRCs, no data-section CRC — and it writes those other records with the library's own record
classes. ``tests/test_io_mcap.py`` holds it to ``Writer``'s bytes, at ``Writer``'s zstd level;
quadc's own files compress at :data:`ZSTD_LEVEL`.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

#: Writer's default chunk size [bytes].
CHUNK_SIZE = 1024 * 1024
#: zstd level of the chunks: on course's 87 chunks (100 MB) level 1 takes 0.15 s where the
#: library's default, 3, takes 0.23 s, and its file is no larger (14.4 MB of chunks, 14.5).
ZSTD_LEVEL = 1
# A message record's opcode and length, then channel id, sequence, log and publish time.
_HEAD = np.dtype(
    [
        ("opcode", "u1"),
        ("length", "<u8"),
        ("channel", "<u2"),
        ("sequence", "<u4"),
        ("log_time", "<u8"),
        ("publish_time", "<u8"),
    ]
)


class _Chunk:
    """The records of the chunk being filled, and its message index."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.size = 0
        self.start_time = 0
        self.end_time = 0
        self.count = 0
        #: Per channel, arrays of (log time, offset in the chunk) rows, in order.
        self.index: dict[int, list[np.ndarray]] = {}

    def add_record(self, record: bytes) -> None:
        self.parts.append(record)
        self.size += len(record)


def _message_index(channel_id: int, entries: list[np.ndarray]) -> bytes:
    """A MessageIndex record: (log_time, offset in the chunk) of a channel's messages."""
    pairs = np.concatenate(entries).astype("<u8").tobytes()
    head = struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + len(pairs), channel_id, len(pairs))
    return head + pairs


class McapFile:
    """An MCAP file built in memory: header, schemas and channels, metadata, then messages.

    Call :meth:`schema` and :meth:`channel` before any message, and :meth:`finish` last.
    """

    def __init__(
        self,
        profile: str,
        library: str,
        chunk_size: int = CHUNK_SIZE,
        zstd_level: int = ZSTD_LEVEL,
    ) -> None:
        self._out = bytearray(MCAP0_MAGIC)
        self._zstd = zstandard.ZstdCompressor(level=zstd_level)
        self._out += self._records(Header(profile, library))
        self._chunk_size = chunk_size
        self._chunk = _Chunk()
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._message_counts: dict[int, int] = {}
        self._message_count = 0
        self._start_time = 0
        self._end_time = 0
        self._chunk_count = 0

    @staticmethod
    def _records(*records: object) -> bytes:
        builder = RecordBuilder()
        for record in records:
            record.write(builder)  # type: ignore[attr-defined]
        return builder.end()

    def schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema; returns its id (1, 2, ...)."""
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas.append(schema)
        self._chunk.add_record(self._records(schema))
        self._maybe_close_chunk()
        return schema.id

    def channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int:
        """Register a channel; returns its id (1, 2, ...)."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=metadata,
        )
        self._channels.append(channel)
        self._chunk.add_record(self._records(channel))
        self._maybe_close_chunk()
        return channel.id

    def metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record, written outside the chunks, and its index."""
        record = self._records(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(len(self._out), len(record), name))
        self._out += record

    def messages(
        self,
        channel_ids: Sequence[int],
        log_times: Sequence[int],
        data: Sequence[bytes],
        sequences: Sequence[int],
    ) -> None:
        """Append messages in order; each is published at its log time [ns]."""
        if not (len(channel_ids) == len(log_times) == len(data) == len(sequences)):
            raise ValueError("channel_ids, log_times, data and sequences differ in length")
        if not data:
            return
        times = np.asarray(log_times, dtype=np.uint64)
        first, last = int(times.min()), int(times.max())
        self._start_time = first if self._message_count == 0 else min(self._start_time, first)
        self._end_time = max(self._end_time, last)
        self._message_count += len(data)
        ids = np.asarray(channel_ids)
        # Counts keyed in the order of each channel's first message, as Writer keys them.
        for channel_id in dict.fromkeys(channel_ids):
            count = int(np.count_nonzero(ids == channel_id))
            self._message_counts[channel_id] = self._message_counts.get(channel_id, 0) + count
        sizes = np.fromiter(map(len, data), dtype=np.int64, count=len(data)) + 31
        ends = np.cumsum(sizes)  # bytes of messages [0, k] together
        begin = 0
        while begin < len(data):
            chunk = self._chunk
            before = ends[begin - 1] if begin else 0
            # The chunk closes after the first message that takes it past the size.
            limit = self._chunk_size - chunk.size + before
            over = max(int(np.searchsorted(ends, limit, "right")), begin)
            stop = min(over + 1, len(data))
            offsets = chunk.size + np.concatenate([[0], ends[begin : stop - 1] - before])
            span = times[begin:stop]
            lo, hi = int(span.min()), int(span.max())
            chunk.start_time = lo if chunk.count == 0 else min(chunk.start_time, lo)
            chunk.end_time = max(chunk.end_time, hi)
            # The records' heads in one array, then each head before its message's data.
            heads = np.empty(stop - begin, dtype=_HEAD)
            heads["opcode"] = Opcode.MESSAGE
            heads["length"] = sizes[begin:stop] - 9
            heads["channel"] = ids[begin:stop]
            heads["sequence"] = np.asarray(sequences[begin:stop])
            heads["log_time"] = span
            heads["publish_time"] = span
            packed = heads.tobytes()
            width = _HEAD.itemsize
            parts: list[bytes] = [b""] * (2 * (stop - begin))
            parts[0::2] = [packed[i : i + width] for i in range(0, len(packed), width)]
            parts[1::2] = data[begin:stop]
            chunk.parts += parts
            # Each channel's (log time, offset) pairs, channels in the order they first come.
            span_ids = ids[begin:stop]
            firsts = np.unique(span_ids, return_index=True)[1]
            for channel_id in span_ids[np.sort(firsts)].tolist():
                mine = span_ids == channel_id
                pairs = np.column_stack([span[mine], offsets[mine].astype(np.uint64)])
                chunk.index.setdefault(channel_id, []).append(pairs)
            chunk.count += stop - begin
            chunk.size += int(ends[stop - 1] - before)
            if chunk.size > self._chunk_size:
                self._close_chunk()
            begin = stop

    def _maybe_close_chunk(self) -> None:
        if self._chunk.size > self._chunk_size:
            self._close_chunk()

    def _close_chunk(self) -> None:
        chunk = self._chunk
        if chunk.count == 0:
            return
        self._chunk_count += 1
        data = b"".join(chunk.parts)
        compressed = self._zstd.compress(data)
        record = self._records(
            Chunk(
                compression="zstd",
                data=compressed,
                message_start_time=chunk.start_time,
                message_end_time=chunk.end_time,
                uncompressed_crc=zlib.crc32(data),
                uncompressed_size=len(data),
            )
        )
        chunk_start = len(self._out)
        self._out += record
        index_start = len(self._out)
        offsets = {}
        for channel_id, entries in chunk.index.items():
            offsets[channel_id] = len(self._out)
            self._out += _message_index(channel_id, entries)
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=chunk.start_time,
                message_end_time=chunk.end_time,
                chunk_start_offset=chunk_start,
                chunk_length=len(record),
                message_index_offsets=offsets,
                message_index_length=len(self._out) - index_start,
                compression="zstd",
                compressed_size=len(compressed),
                uncompressed_size=len(data),
            )
        )
        self._chunk = _Chunk()

    def finish(self) -> bytes:
        """Close the last chunk, write the summary and the footer; returns the file."""
        self._close_chunk()
        self._out += self._records(DataEnd(0))
        summary_start = len(self._out)
        summary = bytearray()
        offsets = []
        statistics = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=self._message_counts,
            chunk_count=self._chunk_count,
            message_count=self._message_count,
            message_end_time=self._end_time,
            message_start_time=self._start_time,
            metadata_count=len(self._metadata_indexes),
            schema_count=len(self._schemas),
        )
        for opcode, group in (
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, []),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        ):
            records = self._records(*group)
            offsets.append(SummaryOffset(opcode, summary_start + len(summary), len(records)))
            summary += records
        offset_start = summary_start + len(summary)
        summary += self._records(*offsets)
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), crc)
        self._out += summary
        self._out += self._records(Footer(summary_start, offset_start, crc))
        self._out += MCAP0_MAGIC
        return bytes(self._out)


__all__ = ["CHUNK_SIZE", "ZSTD_LEVEL", "McapFile"]
