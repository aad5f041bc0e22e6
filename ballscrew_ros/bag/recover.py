"""Rebuild a valid bag from the MCAP file of a recording that was killed (SIGKILL, power loss).

A killed recorder leaves ``<name>.mcap`` without summary/footer and no ``metadata.yaml``. MCAP can be read from
the start without a summary (``mcap.stream_reader``): every chunk that was completely written — the recorder
closes and flushes one every ``chunk_seconds`` — is decoded, the torn tail is dropped, and the messages are written
to a new, finalized bag with the same topics, types, schemas and QoS. An intact ``.mcap`` whose ``metadata.yaml``
is missing, unreadable or does not match it gets its metadata rebuilt from the file's own ``rosbag2`` record.

A bag whose writer is alive (it holds the folder's lock, :mod:`ballscrew_ros.bag.lock`) is refused; a file that
changes while it is read is never renamed. Any OS error (a full disk) is one BagError, and nothing is changed.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import InvalidMagic, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.lock import BagBusy, BagLock, holder
from ballscrew_ros.bag.stats import drops_of
from ballscrew_ros.bag.writer import RUN_DESCRIPTION_KEY, BagWriter, describe_error
from ballscrew_ros.wire.topics import CONTRACT, RUN_DESCRIPTION, relative

RECOVERED_KEY = "ballscrew_ros.recovered"
"""``custom_data`` key of a recovered bag: where it came from and what was saved."""

_STAMPED = {spec.name for spec in CONTRACT if spec.stamped}
_TRAJECTORY = {spec.name for spec in CONTRACT if spec.trajectory}
_READ_ERRORS = (McapError, struct.error, ValueError, KeyError, OSError, EOFError)


@dataclass(slots=True)
class RecoveryReport:
    """What :func:`recover` saved: messages per topic, complete chunks read, bytes of torn tail dropped; or that
    the bag was ``intact``, or that only its ``metadata`` was rebuilt (``problem``: what was wrong with it)."""

    source: str
    output: str
    messages: int = 0
    chunks: int = 0
    dropped_bytes: int = 0
    intact: bool = False
    metadata_only: bool = False
    problem: str = ""
    topics: dict[str, int] = field(default_factory=dict)
    missing: int = 0
    drops: int = 0

    def summary(self) -> str:
        if self.intact:
            return (
                f"{self.source} is intact (complete MCAP summary and a matching metadata.yaml): nothing to recover"
            )
        if self.metadata_only:
            return (
                f"{self.source}: the .mcap is intact but {self.problem}: metadata.yaml rebuilt from it "
                f"({self.messages} messages; the old one kept as metadata.yaml.damaged)"
            )
        per_topic = ", ".join(f"{t}: {n}" for t, n in self.topics.items())
        return (
            f"recovered {self.messages} messages from {self.chunks} complete chunks of {self.source} into "
            f"{self.output} (dropped a torn tail of {self.dropped_bytes} bytes; {self.missing} gaps in k·T stamps)"
            + (
                f"\n  of which {self.missing - self.drops} are samples the controller did not answer, not drops"
                if self.missing > self.drops
                else ""
            )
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


def _summary(mcap_path: Path) -> Any:
    """The MCAP summary (with statistics) of a finalized file, else None."""
    try:
        with mcap_path.open("rb") as f:
            summary = make_reader(f).get_summary()
    except _READ_ERRORS:
        return None
    return summary if summary is not None and summary.statistics is not None else None


def _counts(summary: Any) -> dict[str, int]:
    """Messages per topic of an MCAP summary (topics without messages left out)."""
    out: dict[str, int] = {}
    for cid, n in summary.statistics.channel_message_counts.items():
        if n:
            topic = summary.channels[cid].topic
            out[topic] = out.get(topic, 0) + n
    return out


def metadata_problem(info: Any, mcap_path: Path, summary: Any) -> str | None:
    """What is wrong with the rosbag2 metadata ``info`` of the finalized ``mcap_path`` (None: it matches)."""
    try:
        files = list(info["relative_file_paths"])
        total = int(info["message_count"])
        topics = {t["topic_metadata"]["name"]: int(t["message_count"]) for t in info["topics_with_message_count"]}
    except (KeyError, TypeError, ValueError):
        return "its metadata.yaml is not rosbag2 metadata"
    if files != [mcap_path.name]:
        return f"its metadata.yaml names {files}, not {mcap_path.name}"
    held = _counts(summary)
    if total != sum(held.values()) or {t: n for t, n in topics.items() if n} != held:
        return f"its metadata.yaml claims {total} messages where the .mcap holds {sum(held.values())}"
    return None


def _folder_metadata(folder: Path) -> Any:
    try:
        meta = yaml.safe_load((folder / "metadata.yaml").read_text("utf8"))
        return meta["rosbag2_bagfile_information"]
    except FileNotFoundError:
        return None
    except (yaml.YAMLError, UnicodeDecodeError, KeyError, TypeError, OSError):
        return {}


def _own_metadata(mcap_path: Path, summary: Any) -> dict[str, Any] | None:
    """The rosbag2 metadata a finalized MCAP carries in its ``rosbag2`` metadata record, if it matches the file."""
    try:
        with mcap_path.open("rb") as f:
            records = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
        info = yaml.safe_load(records[0].metadata["serialized_metadata"]) if records else None
    except (*_READ_ERRORS, yaml.YAMLError, IndexError):
        return None
    if not isinstance(info, dict):
        return None
    info = {**info, "relative_file_paths": [mcap_path.name]}  # the file may have been renamed
    for entry in info.get("files") or []:
        if isinstance(entry, dict):
            entry["path"] = mcap_path.name
    return info if metadata_problem(info, mcap_path, summary) is None else None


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


def _lock(folder: Path) -> BagLock | None:
    """The folder's lock for the recovery; BagBusy if its recorder (or another recovery) is alive."""
    try:
        return BagLock(folder, "recovery")
    except BagBusy as exc:
        raise BagBusy(f"{exc} - it is still being recorded; nothing to recover (the recorder finalizes the bag on "
                      "SIGINT/SIGTERM)") from None  # fmt: skip
    except OSError:  # a read-only or full disk: nothing can be writing there either, unless the lock says so
        if holder(folder) is not None:
            raise BagBusy(f"{folder} is in use ({holder(folder)} holds its lock): stop it first") from None
        return None


def recover(path: str | Path, output: str | Path | None = None, *, force: bool = False) -> RecoveryReport:
    """Rebuild a finalized bag from the complete chunks of the (killed) recording at ``path``.

    ``output=None`` rebuilds in place: the new bag replaces the folder's contents and the damaged file is kept as
    ``<name>.mcap.damaged``; an intact ``.mcap`` whose metadata is missing or wrong only gets a new
    ``metadata.yaml``. An intact bag is left alone unless ``force``. Raises BagError (BagBusy while the bag is
    being recorded) if nothing is readable or a file cannot be written.
    """
    src = _find_mcap(Path(path))
    folder = src.parent
    lock = _lock(folder)
    try:
        return _recover(src, output, force)
    except OSError as exc:
        raise BagError(f"{describe_error(exc, folder)}; {folder} is unchanged") from None
    finally:
        if lock is not None:
            lock.release()


def _recover(src: Path, output: str | Path | None, force: bool) -> RecoveryReport:
    folder = src.parent
    report = RecoveryReport(source=str(folder), output=str(output or folder))
    summary = None if force else _summary(src)
    if summary is not None and output is None:
        info = _folder_metadata(folder)
        problem = "it has no metadata.yaml" if info is None else metadata_problem(info, src, summary)
        if problem is None:
            report.intact = True
            return report
        own = _own_metadata(src, summary)
        if own is not None:
            _write_metadata(folder, own)
            report.metadata_only, report.problem = True, problem
            report.messages = int(own["message_count"])
            return report
    before = os.stat(src)
    schemas, channels, messages, report.chunks, report.dropped_bytes = read_complete(src)
    if not channels:
        raise BagError(f"{src}: no complete chunk with a channel: nothing recoverable")
    dest = Path(output) if output is not None else folder.parent / f".{folder.name}.recovering" / folder.name
    if dest.exists():
        raise BagError(f"{dest} exists already; remove it or choose another output")
    try:
        kept = src.name + (".damaged" if output is None else "")
        stats = _rewrite(dest, schemas, channels, messages, report, kept)
        after = os.stat(src)
        if (after.st_size, after.st_mtime_ns) != (before.st_size, before.st_mtime_ns):
            raise BagError(f"{src} changed while it was read (is it still being written?): nothing renamed")
    except BaseException:
        shutil.rmtree(dest.parent if output is None else dest, ignore_errors=True)
        raise
    report.messages, report.missing = stats.messages, stats.missing
    report.drops = drops_of(stats.as_topics())
    if output is None:
        src.rename(src.with_name(src.name + ".damaged"))
        old_meta = folder / "metadata.yaml"
        if old_meta.exists():
            old_meta.rename(folder / "metadata.yaml.damaged")
        for item in dest.iterdir():
            item.rename(folder / item.name)
        shutil.rmtree(dest.parent)
    return report


def _write_metadata(folder: Path, info: dict[str, Any]) -> None:
    """``metadata.yaml`` from ``info`` (the old one, if any, kept as ``metadata.yaml.damaged``)."""
    tmp = folder / "metadata.yaml.tmp"
    try:
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False), "utf8")
    except OSError:
        tmp.unlink(missing_ok=True)
        raise
    old = folder / "metadata.yaml"
    if old.exists():
        old.rename(folder / "metadata.yaml.damaged")
    tmp.rename(old)


def _rewrite(dest: Path, schemas: dict[int, Schema], channels: dict[int, Channel], messages: list[Message],
             report: RecoveryReport, source: str) -> Any:  # fmt: skip
    """The messages into a new finalized bag at ``dest``; its stats (no wall time: the recording's is unknown)."""
    store = get_typestore(Stores.EMPTY)
    writer = BagWriter(dest, compress=True, threaded=False, wall_clock=False)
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
            {"source": source, "chunks": report.chunks, "dropped_bytes": report.dropped_bytes}
        )
    finally:
        stats = writer.close()  # raises BagError after a failed write (a full disk)
    return stats
