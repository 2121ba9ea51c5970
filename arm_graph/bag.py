"""rosbag2 bags (ROS 2 Jazzy layout, MCAP storage) written and read without rclpy.

A bag is a folder ``<name>/`` holding ``<name>_0.mcap`` and ``metadata.yaml``
(``rosbag2_bagfile_information`` version 9). The MCAP file uses the ``ros2``
profile: one ``ros2msg`` schema per message type (its ``.msg`` text followed by
every dependency's, as rosbag2_storage_mcap writes it), ``cdr`` channels whose
metadata carries ``offered_qos_profiles`` and ``topic_type_hash``.

:class:`BagWriter` is the recorder's storage core; :func:`read_bag` and
:func:`bag_info` are for analysis and tests.
"""
from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory

from arm_interfaces.topics import Qos

ROS_DISTRO = "jazzy"
METADATA_VERSION = 9
METADATA_FILE = "metadata.yaml"
STORAGE_IDENTIFIER = "mcap"
MCAP_PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
LIBRARY = "nn_arm_control bag_recorder"
# rosbag2_storage_mcap stores the bag metadata under this MCAP Metadata record name.
MCAP_METADATA_NAME = "rosbag2"
# RMW_DURATION_INFINITE: what DDS reports for an unset deadline, lifespan or lease.
INFINITE_NS = 2**63 - 1

_DEFINITION_SEPARATOR = "=" * 80
# rosbag2_storage_mcap's MSG_FIELD_TYPE_REGEX: the type of each field line of a .msg.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring"})
MCAP_MAGIC = b"\x89MCAP0\r\n"
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:msg/)?([a-zA-Z][a-zA-Z0-9_]*)$")


# --compress choices: MCAP chunk compression (zstd needs the zstandard package, pinned).
CHUNK_COMPRESSION = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD}


class BagError(Exception):
    """A bag folder or MCAP file that cannot be written, read or repaired as asked."""


class BagExistsError(BagError):
    """The output folder of a new bag already exists and overwriting was not asked for."""


class NotABagError(BagError):
    """Overwriting was asked for, but what is at the output path is not a bag this recorder wrote."""


# A crashed arm_bag_repair leaves its staging folder (a bag itself) inside the bag it repaired.
_REPAIR_STAGING = re.compile(r"^\.repair-\d+$")
_METADATA_TMP = METADATA_FILE + ".tmp"


def bag_files(folder: str | os.PathLike) -> list[Path]:
    """Every file of the bag at ``folder``, deepest first, ready to be removed one by one.

    ``folder`` must be recognisably a bag this recorder (or ``arm_bag_repair``)
    wrote: a real folder holding nothing but ``*.mcap`` files (each empty or
    starting with the MCAP magic), at most a rosbag2 ``metadata.yaml``, the
    ``metadata.yaml.tmp`` of an interrupted atomic write and the staging
    folder of an interrupted repair (itself such a bag). A complete bag, a
    partial one left by a killed recorder and an empty folder qualify. Anything
    else raises :class:`NotABagError` naming what does not belong; nothing is
    removed here.
    """
    folder = Path(folder)
    return _bag_files(folder, nested=False)


def _bag_files(folder: Path, nested: bool) -> list[Path]:
    def refuse(why: str):
        raise NotABagError(f"{folder} is not a bag this recorder wrote ({why}); "
                           f"refusing to overwrite it: remove it yourself or choose another path")

    if folder.is_symlink():
        refuse("it is a symbolic link")
    if not folder.is_dir():
        refuse("it is not a folder" if folder.exists() else "it does not exist")
    here = Path.cwd().resolve()
    resolved = folder.resolve()
    if resolved == here or resolved in here.parents:
        refuse("it is the current directory or one of its parents")
    files: list[Path] = []
    for entry in sorted(folder.iterdir()):
        name = entry.name
        if entry.is_symlink():
            refuse(f"{name} is a symbolic link")
        if entry.is_dir():
            if nested or not _REPAIR_STAGING.match(name):
                refuse(f"it holds the folder {name}")
            files += _bag_files(entry, nested=True)
            files.append(entry)
            continue
        if not entry.is_file():
            refuse(f"{name} is not a regular file")
        if name.endswith(".mcap"):
            with open(entry, "rb") as f:
                head = f.read(len(MCAP_MAGIC))
            if head and not MCAP_MAGIC.startswith(head):
                refuse(f"{name} is not an MCAP file")
        elif name == METADATA_FILE:
            try:
                info = yaml.safe_load(entry.read_text())
            except (yaml.YAMLError, UnicodeDecodeError):
                info = None
            if not isinstance(info, dict) or "rosbag2_bagfile_information" not in info:
                refuse(f"{name} is not rosbag2 metadata")
        elif name != _METADATA_TMP:
            refuse(f"it holds {name}, which is not part of a bag")
        files.append(entry)
    return files


def remove_bag(folder: str | os.PathLike) -> None:
    """Delete the bag at ``folder`` (see :func:`bag_files`), or raise :class:`NotABagError`
    having touched nothing. Files go one by one, then the (now empty) folders, so a
    file that appears meanwhile makes the removal fail rather than vanish."""
    folder = Path(folder)
    for path in bag_files(folder):
        if path.is_dir():
            path.rmdir()
        else:
            path.unlink()
    folder.rmdir()


@dataclass(frozen=True)
class OfferedQos:
    """One publisher's QoS, as rosbag2 stores it in ``offered_qos_profiles``.

    Policies are rmw's lowercase names (``keep_last``, ``reliable``,
    ``transient_local``, ``automatic``; ``unknown`` for what discovery does not
    convey, e.g. a remote publisher's history). Durations are nanoseconds.
    """

    reliability: str
    durability: str
    history: str = "unknown"
    depth: int = 0
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    @classmethod
    def from_table(cls, qos: Qos) -> OfferedQos:
        """What a graph publisher built from :mod:`arm_interfaces.topics` offers."""
        return cls(reliability=qos.reliability, durability=qos.durability,
                   history="keep_last", depth=qos.depth)

    def to_yaml(self) -> dict:
        """The mapping rosbag2 Jazzy writes (key order of its Rosbag2QoS encoder)."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _rmw_time(self.deadline_ns),
            "lifespan": _rmw_time(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _rmw_time(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }


def _rmw_time(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def serialize_qos_profiles(profiles: Sequence[OfferedQos]) -> str:
    """The ``offered_qos_profiles`` text of an MCAP channel: a YAML sequence of profiles."""
    return _dump([p.to_yaml() for p in profiles])


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, width=1 << 16)


def share_dir(package: str) -> Path:
    """The ament share directory of an installed package.

    The pip-installed ROS wheels put the ament index under the interpreter's
    prefix without setting ``AMENT_PREFIX_PATH``; that prefix is searched when
    the environment names none.
    """
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, OSError):
        prefix = Path(sys.prefix)
        if (prefix / "share" / "ament_index" / "resource_index" / "packages" / package).is_file():
            return prefix / "share" / package
        raise BagError(f"ROS package {package!r} is not installed (no ament index entry)") from None


def _split_type(type_name: str) -> tuple[str, str]:
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise BagError(f"not a message type name: {type_name!r} (expected pkg/msg/Type)")
    return match.group(1), match.group(2)


def _msg_file(type_name: str, suffix: str) -> Path:
    package, name = _split_type(type_name)
    path = share_dir(package) / "msg" / f"{name}{suffix}"
    if not path.is_file():
        raise BagError(f"no {suffix} file for {type_name}: {path} does not exist")
    return path


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of a message type, as rosbag2_storage_mcap builds it.

    The type's ``.msg`` text, then each dependency not yet included, depth
    first in sorted order, as ``\\n`` + 80 ``=`` + ``\\nMSG: pkg/Type\\n`` + its text.
    """
    seen: set[str] = set()

    def expand(name: str) -> str:
        text = _msg_file(name, ".msg").read_text()
        package = _split_type(name)[0]
        result = text
        for dependency in _dependencies(text, package):
            if dependency not in seen:
                seen.add(dependency)
                result += f"\n{_DEFINITION_SEPARATOR}\nMSG: {dependency}\n" + expand(dependency)
        return result

    return expand(type_name)


def _dependencies(text: str, package: str) -> list[str]:
    found = set()
    for field_type in _FIELD_TYPE.findall(text):
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(found)


def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash of a message type, from its installed ``.json``."""
    description = json.loads(_msg_file(type_name, ".json").read_text())
    for entry in description["type_hashes"]:
        if entry["type_name"] == type_name:
            return entry["hash_string"]
    raise BagError(f"{type_name}: its .json lists no hash for the type itself")


@dataclass(frozen=True)
class TopicSpec:
    """What a bag stores about one topic besides its messages."""

    name: str
    type: str
    # Serialized YAML, the same text in the channel metadata and (parsed) in metadata.yaml.
    offered_qos_profiles: str
    type_description_hash: str
    definition: str

    @classmethod
    def for_type(cls, name: str, type_name: str, offered: Sequence[OfferedQos]) -> TopicSpec:
        """A topic of an installed message type, its schema and hash from the ament index."""
        return cls(name=name, type=type_name, offered_qos_profiles=serialize_qos_profiles(offered),
                   type_description_hash=type_hash(type_name),
                   definition=message_definition(type_name))


@dataclass
class _TopicState:
    spec: TopicSpec
    channel_id: int
    message_count: int = 0


class BagWriter:
    """A bag being written: ``<folder>/<file_name>`` now, ``metadata.yaml`` on :meth:`close`.

    Messages are buffered in one MCAP chunk until :meth:`sync`, which writes
    the chunk and fsyncs; call it about once a second so that a killed process
    loses at most that much (``arm_bag_repair`` restores the rest).
    """

    def __init__(self, folder: str | os.PathLike, *, overwrite: bool = False,
                 file_name: str | None = None, custom_data: dict[str, str] | None = None,
                 compression: str = "none"):
        if compression not in CHUNK_COMPRESSION:
            raise BagError(f"unknown chunk compression {compression!r}: one of {', '.join(CHUNK_COMPRESSION)}")
        self.folder = Path(folder)
        if self.folder.exists() or self.folder.is_symlink():
            if not overwrite:
                raise BagExistsError(f"bag folder {self.folder} already exists")
            remove_bag(self.folder)
        self.folder.mkdir(parents=True)
        self.file_name = file_name or f"{self.folder.name}_0.mcap"
        self.mcap_path = self.folder / self.file_name
        self._file = open(self.mcap_path, "wb")
        # rosbag2's MCAP defaults: chunked, uncompressed; zstd as its storage preset
        # (`ros2 bag record --storage-preset-profile zstd_fast`) compresses each chunk.
        self._writer = Writer(self._file, compression=CHUNK_COMPRESSION[compression])
        self._writer.start(profile=MCAP_PROFILE, library=LIBRARY)
        self._topics: dict[str, _TopicState] = {}
        self._schemas: dict[str, int] = {}
        # metadata.yaml's custom_data (rosbag2 `record --custom-data KEY=VALUE`): what the run was.
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self._unsynced = False
        self._closed = False

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self._topics.values())

    def has_topic(self, name: str) -> bool:
        return name in self._topics

    def add_topic(self, spec: TopicSpec) -> None:
        """Register a topic's schema and channel; messages on it may follow."""
        if spec.name in self._topics:
            raise BagError(f"topic {spec.name} is already in the bag")
        schema_id = self._schemas.get(spec.type)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                name=spec.type, encoding=SCHEMA_ENCODING, data=spec.definition.encode())
            self._schemas[spec.type] = schema_id
        channel_id = self._writer.register_channel(
            topic=spec.name, message_encoding=MESSAGE_ENCODING, schema_id=schema_id,
            metadata={"offered_qos_profiles": spec.offered_qos_profiles,
                      "topic_type_hash": spec.type_description_hash})
        self._topics[spec.name] = _TopicState(spec, channel_id)

    def write(self, topic: str, log_time_ns: int, data: bytes, *,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Append one serialized (CDR) message received at ``log_time_ns``."""
        state = self._topics.get(topic)
        if state is None:
            raise BagError(f"topic {topic} was not added to the bag")
        self._writer.add_message(
            channel_id=state.channel_id, log_time=log_time_ns, data=data,
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            sequence=sequence)
        state.message_count += 1
        self._first_ns = log_time_ns if self._first_ns is None else min(self._first_ns, log_time_ns)
        self._last_ns = log_time_ns if self._last_ns is None else max(self._last_ns, log_time_ns)
        self._unsynced = True

    def sync(self) -> None:
        """Write the buffered chunk and fsync the MCAP file."""
        if self._unsynced and not self._closed:
            self._writer.flush()
            os.fsync(self._file.fileno())
            self._unsynced = False

    def close(self) -> None:
        """Finish the MCAP file (summary, indexes), then write ``metadata.yaml`` atomically."""
        if self._closed:
            return
        self._closed = True
        info = self._metadata()
        self._writer.add_metadata(MCAP_METADATA_NAME, {"serialized_metadata": _dump(info)})
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        _write_atomically(self.folder / METADATA_FILE, _dump({"rosbag2_bagfile_information": info}))

    def _metadata(self) -> dict:
        start = self._first_ns or 0
        duration = (self._last_ns - start) if self._last_ns is not None else 0
        count = self.message_count
        return {
            "version": METADATA_VERSION,
            "storage_identifier": STORAGE_IDENTIFIER,
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {
                    "name": t.spec.name,
                    "type": t.spec.type,
                    "serialization_format": MESSAGE_ENCODING,
                    "offered_qos_profiles": yaml.safe_load(t.spec.offered_qos_profiles) or [],
                    "type_description_hash": t.spec.type_description_hash,
                 },
                 "message_count": t.message_count}
                for t in self._topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{
                "path": self.file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }],
            "custom_data": dict(self.custom_data),
            "ros_distro": ROS_DISTRO,
        }


def _write_atomically(path: Path, text: str) -> None:
    # Readers take the presence of metadata.yaml to mean "complete": it must never be partial.
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def read_metadata(folder: str | os.PathLike) -> dict:
    """The ``rosbag2_bagfile_information`` mapping of a complete bag folder."""
    path = Path(folder) / METADATA_FILE
    if not path.is_file():
        raise BagError(f"{folder}: no {METADATA_FILE}; the recording did not finish "
                       f"(run arm_bag_repair {folder})")
    info = yaml.safe_load(path.read_text())
    if not isinstance(info, dict) or "rosbag2_bagfile_information" not in info:
        raise BagError(f"{path}: not a rosbag2 metadata file")
    return info["rosbag2_bagfile_information"]


def mcap_file(path: str | os.PathLike) -> Path:
    """The MCAP file of a bag folder (or the file itself when given one)."""
    path = Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise BagError(f"{path}: no such bag folder or MCAP file")
    if (path / METADATA_FILE).is_file():
        return path / read_metadata(path)["relative_file_paths"][0]
    if (path / f"{path.name}_0.mcap").is_file():
        return path / f"{path.name}_0.mcap"
    candidates = sorted(path.glob("*.mcap"))
    if len(candidates) != 1:
        raise BagError(f"{path}: expected one .mcap file, found {len(candidates)}")
    return candidates[0]


def read_bag(path: str | os.PathLike) -> dict[str, list[tuple[int, Any]]]:
    """Every message of a complete bag: topic -> [(log_time_ns, decoded message)] in log-time order.

    Messages are decoded with mcap_ros2 from the bag's own schemas, so float64
    fields come back bit-exact.
    """
    mcap_path = mcap_file(path)
    messages: dict[str, list[tuple[int, Any]]] = {}
    try:
        with open(mcap_path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for channel in reader.get_summary().channels.values():
                messages[channel.topic] = []
            for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
                messages[channel.topic].append((message.log_time, decoded))
    except (McapError, EOFError, ValueError) as e:
        raise BagError(f"{mcap_path}: cannot read as a complete MCAP file ({e}); "
                       f"if its recorder was killed, run arm_bag_repair first") from e
    return messages


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: its type and how many messages it holds."""

    type: str
    message_count: int
    offered_qos_profiles: list = field(default_factory=list)


@dataclass(frozen=True)
class BagInfo:
    """Summary of a complete bag, from its ``metadata.yaml``."""

    folder: Path
    files: list[str]
    starting_time_ns: int
    duration_ns: int
    message_count: int
    topics: dict[str, TopicInfo]
    ros_distro: str

    def __str__(self) -> str:
        lines = [f"bag:      {self.folder}",
                 f"files:    {', '.join(self.files)}",
                 f"messages: {self.message_count}",
                 f"start:    {self.starting_time_ns} ns since epoch",
                 f"duration: {self.duration_ns / 1e9:.3f} s",
                 "topics:"]
        width = max((len(name) for name in self.topics), default=0)
        lines += [f"  {name:<{width}}  {t.message_count:>8}  {t.type}"
                  for name, t in sorted(self.topics.items())]
        return "\n".join(lines)


def bag_info(path: str | os.PathLike) -> BagInfo:
    """Summary of a complete bag folder."""
    info = read_metadata(path)
    return BagInfo(
        folder=Path(path),
        files=list(info["relative_file_paths"]),
        starting_time_ns=info["starting_time"]["nanoseconds_since_epoch"],
        duration_ns=info["duration"]["nanoseconds"],
        message_count=info["message_count"],
        topics={t["topic_metadata"]["name"]: TopicInfo(
                    type=t["topic_metadata"]["type"], message_count=t["message_count"],
                    offered_qos_profiles=t["topic_metadata"]["offered_qos_profiles"])
                for t in info["topics_with_message_count"]},
        ros_distro=info["ros_distro"],
    )
