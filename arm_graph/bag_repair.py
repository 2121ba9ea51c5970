"""``arm_bag_repair``: turn the MCAP files of a crashed recording back into a complete bag.

A recorder killed before it finished leaves ``<name>_0.mcap`` without summary
or index and no ``metadata.yaml``. This command reads every record that
survives, front to back, and stops at the first damaged one (a truncated tail).

What it may change, and how:

- only a bag this project's recorder wrote (the MCAP Header's library is
  :data:`arm_graph.bag.LIBRARY`): another program's file is refused, untouched;
- never a bag being recorded (its writer holds :data:`arm_graph.bag.LOCK_FILE`)
  or repaired: refused, or waited for with ``--wait``. The repair holds that lock
  itself (:class:`arm_graph.bag.BagLock`) for its whole rewrite;
- never a file that is already a complete, readable MCAP; a damaged one is
  rewritten beside itself (``<file>.repair-<pid>.tmp``) with every record that
  survives, those it does not interpret too (schemaless channels, attachments,
  metadata records), then renamed over the original in one step;
- every ``.mcap`` file of the folder is kept; ``metadata.yaml`` is written (last,
  atomically) only when it is missing or a file was rewritten, with the
  ``custom_data`` of the old one or, failing that, of the recorder's
  :data:`arm_graph.bag.CUSTOM_DATA_RECORD`. A ``metadata.yaml`` that lists other
  files than the folder's is not this bag's: the repair refuses.
"""
from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.records import Attachment, Channel, DataEnd, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .bag import (CUSTOM_DATA_RECORD, LIBRARY, MCAP_MAGIC, MCAP_METADATA_NAME, METADATA_FILE, BagError, BagInfo,
                  BagLock, bag_info, bag_metadata, check_not_live, write_atomically, written_by_us)


@dataclass
class Salvage:
    """The records read from a possibly truncated MCAP file, in file order."""

    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    # Every data-section record to copy, in file order: schemas, channels, messages,
    # attachments and metadata records.
    records: list = field(default_factory=list)
    # Why reading stopped before the file's footer; None when the file was complete.
    damage: str | None = None


def salvage(mcap_path: Path) -> Salvage:
    """Every record readable from ``mcap_path`` before any damage."""
    with open(mcap_path, "rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{mcap_path}: not an MCAP file")
        f.seek(0)
        size = os.fstat(f.fileno()).st_size
        found = Salvage()
        records = StreamReader(f, validate_crcs=True).records
        in_data, last = True, None
        while True:
            # Records of a chunk are yielded after the whole chunk was read and
            # checked, so this is where the record that fails starts.
            readable = f.tell()
            try:
                record = next(records)
            except StopIteration:
                if in_data or not isinstance(last, Footer):
                    found.damage = "the file ends without summary"
                return found
            # Any failure to parse means the tail is torn or corrupt; what came before stands.
            except Exception as e:  # noqa: BLE001
                if readable == size:
                    found.damage = "the file ends without summary"
                else:
                    reason = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
                    found.damage = f"the last {size - readable} bytes are unreadable ({reason})"
                return found
            last = record
            if isinstance(record, Header):
                found.header = record
            elif isinstance(record, DataEnd):
                in_data = False
            elif not in_data:
                continue   # the summary repeats schemas and channels, and indexes them
            elif isinstance(record, Schema):
                found.schemas[record.id] = record
                found.records.append(record)
            elif isinstance(record, Channel):
                found.channels[record.id] = record
                found.records.append(record)
            elif isinstance(record, Message):
                found.messages.append(record)
                found.records.append(record)
            elif isinstance(record, (Attachment, Metadata)):
                found.records.append(record)


def rewrite(mcap_path: Path, found: Salvage) -> None:
    """Write what ``found`` holds as a complete MCAP file beside ``mcap_path``, then rename it
    over ``mcap_path`` (one step: a crash leaves either file whole)."""
    tmp = mcap_path.with_name(f"{mcap_path.name}.repair-{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            writer = Writer(f, compression=CompressionType.NONE)
            header = found.header or Header(profile="", library=LIBRARY)
            writer.start(profile=header.profile, library=header.library)
            schema_ids, channel_ids = {0: 0}, {}
            for record in found.records:
                if isinstance(record, Schema):
                    schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                elif isinstance(record, Channel):
                    if record.schema_id not in schema_ids:
                        continue   # its schema was lost: its messages cannot be read
                    channel_ids[record.id] = writer.register_channel(
                        record.topic, record.message_encoding, schema_ids[record.schema_id],
                        dict(record.metadata))
                elif isinstance(record, Message):
                    if record.channel_id in channel_ids:
                        writer.add_message(channel_ids[record.channel_id], record.log_time, record.data,
                                           record.publish_time, record.sequence)
                elif isinstance(record, Attachment):
                    writer.add_attachment(record.create_time, record.log_time, record.name,
                                          record.media_type, record.data)
                elif isinstance(record, Metadata) and record.name != MCAP_METADATA_NAME:
                    # rosbag2's record describes the bag as closed; the one after the repair is new.
                    writer.add_metadata(record.name, dict(record.metadata))
            writer.finish()
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, mcap_path)
    finally:
        tmp.unlink(missing_ok=True)


def _bag_folder_and_files(path: Path) -> tuple[Path, list[Path]]:
    if path.is_file():
        folder = path.parent
    elif path.is_dir():
        folder = path
    else:
        raise BagError(f"{path}: no such bag folder or MCAP file")
    files = sorted(folder.glob("*.mcap")) if path.is_dir() or (folder / METADATA_FILE).exists() else [path]
    if not files:
        raise BagError(f"{path}: no .mcap file to repair")
    return folder, files


def _old_metadata(folder: Path, files: list[Path]) -> dict | None:
    """The folder's metadata.yaml, if it is this bag's; BagError if it belongs to something else."""
    path = folder / METADATA_FILE
    if not path.exists():
        return None
    try:
        info = yaml.safe_load(path.read_bytes())
        info = info["rosbag2_bagfile_information"]
        listed = sorted(info["relative_file_paths"])
    except Exception:  # noqa: BLE001 - whatever it is, it is not metadata of this bag
        raise BagError(f"{path} is not rosbag2 metadata; arm_bag_repair leaves it and the bag untouched") from None
    if listed != sorted(f.name for f in files):
        raise BagError(f"{path} lists {', '.join(listed)}, the folder holds {', '.join(f.name for f in files)}; "
                       f"it is not this bag's metadata, so arm_bag_repair leaves the bag untouched")
    return info


def _custom_data(old: dict | None, salvaged: list[Salvage]) -> dict:
    if old and isinstance(old.get("custom_data"), dict):
        return old["custom_data"]
    for found in salvaged:
        for record in found.records:
            if isinstance(record, Metadata) and record.name == MCAP_METADATA_NAME:
                info = yaml.safe_load(record.metadata.get("serialized_metadata", "")) or {}
                if isinstance(info.get("custom_data"), dict):
                    return info["custom_data"]
            if isinstance(record, Metadata) and record.name == CUSTOM_DATA_RECORD:
                return dict(record.metadata)
    return {}


def _refuse_foreign(files: list[Path]) -> None:
    for f in files:
        ours = written_by_us(f)
        if ours is False:
            raise BagError(f"{f} was not written by this project's recorder; arm_bag_repair changes only "
                           f"the bags it wrote, and left this one untouched")
        if ours is None:
            raise BagError(f"{f}: not an MCAP file this project's recorder wrote (no readable header)")


def repair(path: str | os.PathLike, wait: bool = False) -> tuple[BagInfo, Salvage]:
    """Make the bag around ``path`` (its folder or one of its .mcap files) complete again from
    what survives; (the bag's summary, what was read from its first damaged file, else its first file).

    The bag's lock is held from before its files are read until its metadata.yaml is written,
    so that no second repair, recorder or reader sees it half rewritten."""
    folder, files = _bag_folder_and_files(Path(path))
    check_not_live(folder, wait)
    _refuse_foreign(files)   # before the lock file: another program's folder gets nothing, not even that
    with BagLock(folder, wait):
        folder, files = _bag_folder_and_files(Path(path))   # as the recording (--wait) or a repair left it
        _refuse_foreign(files)
        old = _old_metadata(folder, files)
        salvaged = [salvage(f) for f in files]
        damaged = [(f, s) for f, s in zip(files, salvaged) if s.damage is not None]
        for f, found in damaged:
            rewrite(f, found)
        if old is None or damaged:
            info = bag_metadata(folder, [f.name for f in files], _custom_data(old, salvaged))
            write_atomically(folder / METADATA_FILE, yaml.safe_dump({"rosbag2_bagfile_information": info},
                                                                     sort_keys=False, width=1 << 16))
        # Releasing removes the lock file: a killed recorder's, if there was one.
        return bag_info(folder), (damaged[0][1] if damaged else salvaged[0])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="arm_bag_repair",
        description="Rebuild metadata.yaml and the MCAP summary/index of a bag whose recorder "
                    "was killed, from the records that survive in its .mcap files. Only bags "
                    "this project's recorder wrote; never one being recorded.")
    parser.add_argument("bag", help="the bag folder, or its .mcap file")
    parser.add_argument("--wait", action="store_true",
                        help="if the bag is being recorded, wait until the recording ends")
    args = parser.parse_args(argv)
    try:
        info, found = repair(args.bag, args.wait)
    except (BagError, OSError) as e:
        print(f"arm_bag_repair: {e}", file=sys.stderr)
        return 2
    kept = info.message_count
    state = found.damage or "the file was complete and is unchanged"
    print(f"recovered {kept} messages on {len(info.topics)} topics; {state}")
    print(info)
    return 0


if __name__ == "__main__":
    sys.exit(main())
