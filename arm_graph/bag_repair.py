"""``arm_bag_repair``: turn the MCAP file of a crashed recording back into a complete bag.

A recorder killed before it finished leaves ``<name>_0.mcap`` without summary
or index and no ``metadata.yaml``. This command reads every record that
survives, front to back, stops at the first damaged one (a truncated tail),
rewrites the MCAP file with summary and indexes, then writes ``metadata.yaml``.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from .bag import MCAP_MAGIC, METADATA_FILE, BagError, BagInfo, BagWriter, TopicSpec, bag_info, mcap_file


@dataclass
class Salvage:
    """The records read from a possibly truncated MCAP file, in file order."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    # Why reading stopped before the file's footer; None when the file was complete.
    damage: str | None = None


def salvage(mcap_path: Path) -> Salvage:
    """Every schema, channel and message readable from ``mcap_path`` before any damage."""
    with open(mcap_path, "rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{mcap_path}: not an MCAP file")
        f.seek(0)
        size = os.fstat(f.fileno()).st_size
        found = Salvage()
        records = StreamReader(f, validate_crcs=True).records
        while True:
            # Records of a chunk are yielded after the whole chunk was read and
            # checked, so this is where the record that fails starts.
            readable = f.tell()
            try:
                record = next(records)
            except StopIteration:
                return found
            # Any failure to parse means the tail is torn or corrupt; what came before stands.
            except Exception as e:  # noqa: BLE001
                if readable == size:
                    found.damage = "the file ends without summary"
                else:
                    reason = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
                    found.damage = f"the last {size - readable} bytes are unreadable ({reason})"
                return found
            if isinstance(record, Schema):
                found.schemas[record.id] = record
            elif isinstance(record, Channel):
                found.channels[record.id] = record
            elif isinstance(record, Message):
                found.messages.append(record)


def repair(path: str | os.PathLike) -> tuple[BagInfo, Salvage]:
    """Rebuild the bag around ``path`` (its folder or its .mcap file) from what survives."""
    mcap_path = mcap_file(path)
    folder = mcap_path.parent
    found = salvage(mcap_path)
    # Write the new bag in a folder inside the old one, then move it up: the MCAP
    # file first, metadata.yaml last, so a crash here still leaves a repairable bag.
    staging = folder / f".repair-{os.getpid()}"
    try:
        with BagWriter(staging, overwrite=True, file_name=mcap_path.name) as writer:
            topic_of = {}
            for channel_id, channel in found.channels.items():
                schema = found.schemas.get(channel.schema_id)
                if schema is None:
                    continue
                writer.add_topic(TopicSpec(
                    name=channel.topic, type=schema.name,
                    offered_qos_profiles=channel.metadata.get("offered_qos_profiles", ""),
                    type_description_hash=channel.metadata.get("topic_type_hash", ""),
                    definition=schema.data.decode()))
                topic_of[channel_id] = channel.topic
            for message in found.messages:
                topic = topic_of.get(message.channel_id)
                if topic is not None:
                    writer.write(topic, message.log_time, message.data,
                                 publish_time_ns=message.publish_time, sequence=message.sequence)
        (folder / METADATA_FILE).unlink(missing_ok=True)
        os.replace(staging / mcap_path.name, mcap_path)
        os.replace(staging / METADATA_FILE, folder / METADATA_FILE)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return bag_info(folder), found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="arm_bag_repair",
        description="Rebuild metadata.yaml and the MCAP summary/index of a bag whose recorder "
                    "was killed, from the records that survive in its .mcap file.")
    parser.add_argument("bag", help="the bag folder, or its .mcap file")
    args = parser.parse_args(argv)
    try:
        info, found = repair(args.bag)
    except (BagError, OSError) as e:
        print(f"arm_bag_repair: {e}", file=sys.stderr)
        return 2
    kept = info.message_count
    dropped = len(found.messages) - kept
    state = found.damage or "the file was complete"
    print(f"recovered {kept} messages on {len(info.topics)} topics; {state}"
          + (f"; {dropped} messages without a schema dropped" if dropped else ""))
    print(info)
    return 0


if __name__ == "__main__":
    sys.exit(main())
