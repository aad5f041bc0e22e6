"""Rebuild a valid bag from the MCAP file of a recording that was killed (SIGKILL, power loss).

A killed recorder leaves ``<name>.mcap`` without summary/footer and no ``metadata.yaml``. MCAP can be read from
the start without a summary (``mcap.stream_reader``): every chunk that was completely written — the recorder
closes and flushes one every ``chunk_seconds`` — is decoded, the torn tail is dropped, and the messages are written
to a new, finalized bag with the same topics, types, schemas and QoS.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import struct
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import InvalidMagic, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.writer import RUN_DESCRIPTION_KEY, BagWriter
from ballscrew_ros.wire.topics import CONTRACT, RUN_DESCRIPTION, relative

RECOVERED_KEY = "ballscrew_ros.recovered"
"""``custom_data`` key of a recovered bag: where it came from and what was saved."""

_STAMPED = {spec.name for spec in CONTRACT if spec.stamped}
_TRAJECTORY = {spec.name for spec in CONTRACT if spec.trajectory}


@dataclass(slots=True)
class RecoveryReport:
    """What :func:`recover` saved: messages per topic, complete chunks read, bytes of torn tail dropped."""

    source: str
    output: str
    messages: int = 0
    chunks: int = 0
    dropped_bytes: int = 0
    intact: bool = False
    topics: dict[str, int] = field(default_factory=dict)
    missing: int = 0

    def summary(self) -> str:
        if self.intact:
            return f"{self.source} is intact (complete MCAP summary and metadata.yaml): nothing to recover"
        per_topic = ", ".join(f"{t}: {n}" for t, n in self.topics.items())
        return (
            f"recovered {self.messages} messages from {self.chunks} complete chunks of {self.source} into "
            f"{self.output} (dropped a torn tail of {self.dropped_bytes} bytes; {self.missing} gaps in k·T stamps)"
            + (f"\n  {per_topic}" if per_topic else "")
        )


def _find_mcap(path: Path) -> Path:
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"{path}: not an MCAP file or bag folder")
        return path
    if not path.is_dir():
        raise BagError(f"{path}: no such bag folder")
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: no .mcap file to recover")
    if len(files) > 1:
        raise BagError(f"{path}: several .mcap files {[f.name for f in files]}; pass the one to recover")
    return files[0]


def is_intact(mcap_path: Path) -> bool:
    """True if the MCAP file has a readable summary and its folder a ``metadata.yaml``."""
    if not (mcap_path.parent / "metadata.yaml").is_file():
        return False
    try:
        with mcap_path.open("rb") as f:
            return make_reader(f).get_summary() is not None
    except (McapError, struct.error, ValueError, OSError, EOFError):
        return False


def read_complete(mcap_path: Path) -> tuple[dict[int, Schema], dict[int, Channel], list[Message], int, int]:
    """Schemas, channels and messages of the complete chunks (and top-level records) before the first bad byte,
    the number of complete chunks and the bytes after them: what :func:`recover` would save. Works on a file
    that is still being written."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    chunks = 0
    good_end = 0
    size = mcap_path.stat().st_size
    with mcap_path.open("rb") as f:
        reader = StreamReader(f, emit_chunks=True, record_size_limit=size)
        try:
            for record in reader.records:
                inner = breakup_chunk(record) if isinstance(record, Chunk) else [record]
                for rec in inner:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        channels[rec.id] = rec
                    elif isinstance(rec, Message):
                        messages.append(rec)
                chunks += isinstance(record, Chunk)
                good_end = f.tell()
        except InvalidMagic:
            if good_end == 0:
                raise BagError(f"{mcap_path}: not an MCAP file (bad magic)") from None
        except Exception:  # any error in a torn record just ends the readable part
            pass
    return schemas, channels, messages, chunks, max(0, size - good_end)


def _qos_of(channel: Channel) -> list[Qos]:
    text = channel.metadata.get("offered_qos_profiles", "")
    if not text:
        return []
    try:
        value = yaml.safe_load(text)
        return parse_qos(value if isinstance(value, list) else text)
    except Exception:  # QoS is informative only; a bad string never blocks a recovery
        return []


def recover(path: str | Path, output: str | Path | None = None, *, force: bool = False) -> RecoveryReport:
    """Rebuild a finalized bag from the complete chunks of the (killed) recording at ``path``.

    ``output=None`` rebuilds in place: the new bag replaces the folder's contents and the damaged file is kept as
    ``<name>.mcap.damaged``. An intact bag is left alone unless ``force``. Raises BagError if nothing is readable.
    """
    src = _find_mcap(Path(path))
    folder = src.parent
    report = RecoveryReport(source=str(folder), output=str(output or folder))
    if not force and output is None and is_intact(src):
        report.intact = True
        return report
    schemas, channels, messages, report.chunks, report.dropped_bytes = read_complete(src)
    if not channels:
        raise BagError(f"{src}: no complete chunk with a channel: nothing recoverable")
    dest = Path(output) if output is not None else folder.parent / f".{folder.name}.recovering" / folder.name
    if dest.exists():
        raise BagError(f"{dest} exists already; remove it or choose another output")
    store = get_typestore(Stores.EMPTY)
    writer = BagWriter(dest, compress=True, threaded=False)
    handles: dict[int, int] = {}
    descriptions: list[object] = []
    try:
        for cid, channel in sorted(channels.items()):
            schema = schemas.get(channel.schema_id)
            if schema is None:
                continue
            msgdef = schema.data.decode("utf8")
            if schema.name not in store.fielddefs:
                store.register(get_types_from_msg(msgdef, schema.name))
            qos = _qos_of(channel)
            handles[cid] = writer.add_topic(
                channel.topic,
                schema.name,
                qos=qos[0] if qos else None,
                stamped=relative(channel.topic) in _STAMPED,
                trajectory=relative(channel.topic) in _TRAJECTORY,
                msgdef=msgdef,
                rihs01=store.hash_rihs01(schema.name),
            )
        for msg in sorted(messages, key=lambda m: m.log_time):
            handle = handles.get(msg.channel_id)
            if handle is None:
                continue
            writer.put(handle, msg.log_time, msg.data)
            channel = channels[msg.channel_id]
            report.topics[channel.topic] = report.topics.get(channel.topic, 0) + 1
            if relative(channel.topic) == RUN_DESCRIPTION.name:
                text = store.deserialize_cdr(msg.data, "std_msgs/msg/String").data
                with contextlib.suppress(json.JSONDecodeError):
                    descriptions.append(json.loads(text))
        if descriptions:
            writer.custom_data[RUN_DESCRIPTION_KEY] = json.dumps(descriptions)
        writer.custom_data[RECOVERED_KEY] = json.dumps(
            {"source": src.name, "chunks": report.chunks, "dropped_bytes": report.dropped_bytes}
        )
        stats = writer.close()
    except BaseException:
        shutil.rmtree(dest.parent if output is None else dest, ignore_errors=True)
        raise
    report.messages = stats.messages
    report.missing = stats.missing
    if output is None:
        src.rename(src.with_name(src.name + ".damaged"))
        old_meta = folder / "metadata.yaml"
        if old_meta.exists():
            old_meta.rename(folder / "metadata.yaml.damaged")
        for item in dest.iterdir():
            item.rename(folder / item.name)
        shutil.rmtree(dest.parent)
    return report
