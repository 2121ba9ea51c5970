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

import errno
import fcntl
import json
import os
import re
import struct
import sys
import time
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


class BagInUseError(BagError):
    """The bag is being written right now: its writer holds the bag's lock (:data:`LOCK_FILE`)."""


class BagWriteError(BagError):
    """A write of the bag failed: the bag was closed as it stands (no ``metadata.yaml``)."""


class DiskFullError(BagWriteError):
    """The bag's file system is full: the bag was closed as it stands (no ``metadata.yaml``)."""


# A crashed arm_bag_repair leaves its staging folder (a bag itself) inside the bag it repaired
# (older versions), or its staging file beside the file it repaired.
_REPAIR_STAGING = re.compile(r"^\.repair-\d+$")
_REPAIR_TMP = re.compile(r"^.+\.mcap\.repair-\d+\.tmp$")
_METADATA_TMP = METADATA_FILE + ".tmp"
# The advisory lock (flock) a bag's writer holds from before its first byte until metadata.yaml
# is written: every tool that reads, repairs or replaces a bag asks it first (docs/decisions.md).
LOCK_FILE = ".recording.lock"
# A Metadata record written first in every MCAP file this recorder writes: the bag's custom_data,
# so that arm_bag_repair can restore it from a file whose recorder was killed.
CUSTOM_DATA_RECORD = "nn_arm_control.custom_data"


# What a lock file's holder is doing, after its pid: the recorder writes "record", arm_bag_repair
# "repair" (older recorders wrote the pid alone).
_LOCK_ACTIVITY = {"record": "recorded", "repair": "repaired"}


def _lock_holder(fd: int) -> tuple[str, str]:
    """(who holds the lock file ``fd``, e.g. "pid 1234"; what it does: "recorded" or "repaired")."""
    try:
        text = os.pread(fd, 200, 0).decode(errors="replace").split()
    except OSError:
        text = []
    who = f"pid {text[0]}" if text and text[0].isdigit() else "a process"
    return who, _LOCK_ACTIVITY.get(text[1] if len(text) > 1 else "record", "recorded")


# The lock files this process holds through BagLock, as (device, inode): its own reads of the
# bag it holds (the repair's summary) are not refused.
_HELD: set[tuple[int, int]] = set()


def _live(folder: str | os.PathLike) -> tuple[str, str] | None:
    path = Path(folder) / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        if (st.st_dev, st.st_ino) in _HELD:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _lock_holder(fd)
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def live_writer(folder: str | os.PathLike) -> str | None:
    """Who is writing the bag at ``folder`` right now ("pid 1234"), recording or repairing it,
    or None when no one is.

    A lock file nobody holds is what a killed recorder leaves: the bag is not live then.
    """
    live = _live(folder)
    return None if live is None else live[0]


def in_use_message(folder: str | os.PathLike, holder: str, activity: str = "recorded") -> str:
    what = "recording" if activity == "recorded" else "repair"
    return (f"{folder} is being {activity} right now ({holder} holds {Path(folder) / LOCK_FILE}); "
            f"wait until the {what} ends (--wait), or stop it first")


def check_not_live(folder: str | os.PathLike, wait: bool = False) -> None:
    """BagInUseError (one line naming the writer) if the bag at ``folder`` is being written;
    with ``wait``, block until its writer has closed it instead."""
    live = _live(folder)
    if live is None:
        return
    if not wait:
        raise BagInUseError(in_use_message(folder, *live))
    _say_waiting(folder, *live)
    path = Path(folder) / LOCK_FILE
    while True:
        try:
            fd = os.open(path, os.O_RDONLY)
        except OSError:
            return   # removed: the writer closed the bag
        try:
            fcntl.flock(fd, fcntl.LOCK_SH)   # blocks until the writer lets go
            if os.fstat(fd).st_nlink == 0 or live_writer(folder) is None:
                return
        finally:
            os.close(fd)
        time.sleep(0.05)


def _say_waiting(folder, holder: str, activity: str) -> None:
    what = "recording" if activity == "recorded" else "repair"
    print(f"waiting for the {what} of {folder} ({holder}) to end", file=sys.stderr, flush=True)


class BagLock:
    """The bag's lock (:data:`LOCK_FILE`) held by ``arm_bag_repair`` while it rewrites the bag:
    every other repair, recorder, overwrite, report, player and export refuses the bag (or
    waits, with ``--wait``) until :meth:`release`, as they do while the bag is recorded.

    The lock file may be a killed recorder's, which nobody holds, so it is opened without
    O_EXCL. A holder removes the file as it lets go: a lock won on a file that is no longer
    the folder's guards nothing, so it is taken again on the file now there."""

    def __init__(self, folder: str | os.PathLike, wait: bool = False, activity: str = "repair"):
        self.folder = Path(folder)
        path = self.folder / LOCK_FILE
        said = False
        while True:
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e:
                raise BagError(f"{self.folder}: cannot take the bag's lock {path.name} "
                               f"({e.strerror or e}); a repair writes into the bag's folder") from None
            try:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    holder = _lock_holder(fd)
                    if not wait:
                        raise BagInUseError(in_use_message(folder, *holder)) from None
                    if not said:
                        _say_waiting(folder, *holder)
                        said = True
                    fcntl.flock(fd, fcntl.LOCK_EX)
                if _same_file(fd, path):
                    break
            except BaseException:
                os.close(fd)
                raise
            os.close(fd)
        self._fd = fd
        st = os.fstat(fd)
        self._key = (st.st_dev, st.st_ino)
        _HELD.add(self._key)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} {activity}\n".encode(), 0)

    def release(self) -> None:
        if self._fd is None:
            return
        _HELD.discard(self._key)
        try:
            os.unlink(self.folder / LOCK_FILE)   # before letting go: see the class's docstring
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> BagLock:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except OSError:
        return False
    mine = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (mine.st_dev, mine.st_ino)


def written_by_us(mcap_path: str | os.PathLike) -> bool | None:
    """True if the MCAP file's Header names this recorder (:data:`LIBRARY`), False if it names
    another program, None if it has no readable Header."""
    try:
        with open(mcap_path, "rb") as f:
            head = f.read(len(MCAP_MAGIC) + 9 + 4 + 512)
    except OSError:
        return None
    if not head.startswith(MCAP_MAGIC) or len(head) < len(MCAP_MAGIC) + 13 or head[len(MCAP_MAGIC)] != 0x01:
        return None
    at = len(MCAP_MAGIC) + 9
    n = int.from_bytes(head[at:at + 4], "little")
    at += 4 + n
    if at + 4 > len(head):
        return None
    n = int.from_bytes(head[at:at + 4], "little")
    library = head[at + 4:at + 4 + n]
    return library.decode(errors="replace") == LIBRARY if len(library) == n else None


def repair_hint(mcap_path: str | os.PathLike) -> str:
    """What a tool that cannot read ``mcap_path`` tells its user to do: run arm_bag_repair, but
    only on a file this recorder wrote (a repair never touches another program's file)."""
    ours = written_by_us(mcap_path)
    if ours:
        return "if its recorder was killed, run arm_bag_repair first"
    if ours is False:
        return "it was not written by this project's recorder, and arm_bag_repair will not change it"
    return "it is not an MCAP file this project's recorder wrote"


def bag_files(folder: str | os.PathLike) -> list[Path]:
    """Every file of the bag at ``folder``, deepest first, ready to be removed one by one.

    ``folder`` must be recognisably a bag this recorder (or ``arm_bag_repair``)
    wrote: a real folder holding nothing but ``*.mcap`` files (each empty or
    starting with the MCAP magic, and none whose Header names another program:
    see :func:`written_by_us`), at most a rosbag2 ``metadata.yaml``, the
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
    live = _live(folder)
    if live is not None:
        raise BagInUseError(in_use_message(folder, *live) + "; refusing to overwrite it")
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
            if written_by_us(entry) is False:   # None: too short to tell, what a killed recorder may leave
                refuse(f"{name} was written by another program")
        elif name == METADATA_FILE:
            try:
                info = yaml.safe_load(entry.read_text())
            except (yaml.YAMLError, UnicodeDecodeError):
                info = None
            if not isinstance(info, dict) or "rosbag2_bagfile_information" not in info:
                refuse(f"{name} is not rosbag2 metadata")
        elif name not in (_METADATA_TMP, LOCK_FILE) and not _REPAIR_TMP.match(name):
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
        self._closed = False
        # The lock first: from here until metadata.yaml is written the folder is this writer's.
        self._lock = os.open(self.folder / LOCK_FILE, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.write(self._lock, f"{os.getpid()} record\n".encode())
        self.file_name = file_name or f"{self.folder.name}_0.mcap"
        self.mcap_path = self.folder / self.file_name
        self._file = None
        # metadata.yaml's custom_data (rosbag2 `record --custom-data KEY=VALUE`): what the run was.
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._topics: dict[str, _TopicState] = {}
        self._schemas: dict[str, int] = {}
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self._unsynced = False
        with self._guard():
            self._file = open(self.mcap_path, "wb")
            # rosbag2's MCAP defaults: chunked, uncompressed; zstd as its storage preset
            # (`ros2 bag record --storage-preset-profile zstd_fast`) compresses each chunk.
            self._writer = Writer(self._file, compression=CHUNK_COMPRESSION[compression])
            self._writer.start(profile=MCAP_PROFILE, library=LIBRARY)
            self._writer.add_metadata(CUSTOM_DATA_RECORD, dict(self.custom_data))

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, kind, value, tb) -> None:
        # A failure part way leaves the bag as it stands, without metadata.yaml: never a
        # complete-looking bag for an incomplete output.
        if kind is None:
            self.close()
        else:
            self.abort()

    def _guard(self):
        return _WriteGuard(self)

    def abort(self) -> None:
        """Close the MCAP file as it stands (no summary, no ``metadata.yaml``) and let go of the
        lock: what a killed recorder leaves, so ``arm_bag_repair`` can restore what was written."""
        if self._closed:
            return
        self._closed = True
        if self._file is not None:
            try:
                self._writer.flush()   # the buffered chunk, if the disk takes it
            except (OSError, AttributeError):
                pass
            try:
                self._file.close()
            except OSError:
                pass   # the buffer that could not be written (a full disk) is lost, the rest stands
        self._release()

    def _release(self) -> None:
        try:
            os.unlink(self.folder / LOCK_FILE)
        except OSError:
            pass
        os.close(self._lock)

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self._topics.values())

    def has_topic(self, name: str) -> bool:
        return name in self._topics

    def add_topic(self, spec: TopicSpec) -> None:
        """Register a topic's schema and channel; messages on it may follow."""
        if spec.name in self._topics:
            raise BagError(f"topic {spec.name} is already in the bag")
        with self._guard():
            self._add_topic(spec)

    def _add_topic(self, spec: TopicSpec) -> None:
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
        if self._closed:
            raise BagError(f"bag {self.folder} is closed")
        with self._guard():
            self._writer.add_message(
                channel_id=state.channel_id, log_time=log_time_ns, data=data,
                publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                sequence=sequence)
        state.message_count += 1
        self._first_ns = log_time_ns if self._first_ns is None else min(self._first_ns, log_time_ns)
        self._last_ns = log_time_ns if self._last_ns is None else max(self._last_ns, log_time_ns)
        self._unsynced = True

    def write_many(self, records: Sequence[tuple[str, int, bytes]]) -> None:
        """Append serialized messages ``(topic, log_time_ns, data)`` in order: the same records as
        :meth:`write` for each, under one write guard (the recorder's batches)."""
        if self._closed:
            raise BagError(f"bag {self.folder} is closed")
        topics, add = self._topics, self._writer.add_message
        first, last = self._first_ns, self._last_ns
        try:
            with self._guard():
                for topic, log_time_ns, data in records:
                    state = topics.get(topic)
                    if state is None:
                        raise BagError(f"topic {topic} was not added to the bag")
                    add(channel_id=state.channel_id, log_time=log_time_ns, data=data, publish_time=log_time_ns,
                        sequence=0)
                    state.message_count += 1
                    if first is None or log_time_ns < first:
                        first = log_time_ns
                    if last is None or log_time_ns > last:
                        last = log_time_ns
        finally:
            self._first_ns, self._last_ns = first, last
            self._unsynced = self._unsynced or bool(records)

    def sync(self) -> None:
        """Write the buffered chunk and fsync the MCAP file."""
        if self._unsynced and not self._closed:
            with self._guard():
                self._writer.flush()
                self._file.flush()
                os.fsync(self._file.fileno())
            self._unsynced = False

    def close(self) -> None:
        """Finish the MCAP file (summary, indexes), then write ``metadata.yaml`` atomically."""
        if self._closed:
            return
        info = self._metadata()
        with self._guard():
            self._writer.add_metadata(MCAP_METADATA_NAME, {"serialized_metadata": _dump(info)})
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            write_atomically(self.folder / METADATA_FILE, _dump({"rosbag2_bagfile_information": info}))
        self._closed = True
        self._release()

    def _metadata(self) -> dict:
        start = self._first_ns or 0
        duration = (self._last_ns - start) if self._last_ns is not None else 0
        topics = [(t.spec.name, t.spec.type, MESSAGE_ENCODING, t.spec.offered_qos_profiles,
                   t.spec.type_description_hash, t.message_count) for t in self._topics.values()]
        return _metadata_dict([(self.file_name, start, duration, self.message_count)], topics, self.custom_data)


def _metadata_dict(files: list[tuple[str, int, int, int]], topics: list[tuple], custom_data: dict) -> dict:
    """rosbag2's metadata: ``files`` (name, start ns, duration ns, messages), ``topics`` (name,
    type, serialization format, offered QoS text, type hash, messages)."""
    starts = [f[1] for f in files if f[3]]
    ends = [f[1] + f[2] for f in files if f[3]]
    start = min(starts) if starts else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": (max(ends) - start) if ends else 0},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f[3] for f in files),
        "topics_with_message_count": [
            {"topic_metadata": {
                "name": name,
                "type": type_name,
                "serialization_format": encoding,
                "offered_qos_profiles": _qos_list(qos),
                "type_description_hash": type_hash_text,
             },
             "message_count": count}
            for name, type_name, encoding, qos, type_hash_text, count in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f[0] for f in files],
        "files": [{
            "path": name,
            "starting_time": {"nanoseconds_since_epoch": f_start},
            "duration": {"nanoseconds": f_duration},
            "message_count": count,
        } for name, f_start, f_duration, count in files],
        "custom_data": {str(k): str(v) for k, v in custom_data.items()},
        "ros_distro": ROS_DISTRO,
    }


def _qos_list(text: str) -> list:
    try:
        qos = yaml.safe_load(text or "")
    except yaml.YAMLError:
        return []
    return qos if isinstance(qos, list) else []


def bag_metadata(folder: Path, file_names: list[str], custom_data: dict) -> dict:
    """The ``rosbag2_bagfile_information`` of the bag made of these complete MCAP files of ``folder``,
    from their summaries (a topic in several files counts once, its messages summed)."""
    files, topics = [], {}
    for name in file_names:
        with open(folder / name, "rb") as f:
            summary = make_reader(f).get_summary()
        stats = summary.statistics
        count = stats.message_count if stats else 0
        start = stats.message_start_time if stats and count else 0
        files.append((name, start, (stats.message_end_time - start) if stats and count else 0, count))
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            n = stats.channel_message_counts.get(channel.id, 0) if stats else 0
            key = channel.topic
            if key in topics:
                topics[key][5] += n
                continue
            topics[key] = [channel.topic, schema.name if schema else "", channel.message_encoding,
                           channel.metadata.get("offered_qos_profiles", ""),
                           channel.metadata.get("topic_type_hash", ""), n]
    return _metadata_dict(files, [tuple(t) for t in topics.values()], custom_data)


class _WriteGuard:
    """Around every write of a :class:`BagWriter`: a full disk (or any other failed write)
    aborts the bag as it stands and becomes one :class:`BagError` naming the bag."""

    def __init__(self, writer: BagWriter):
        self.writer = writer

    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        if kind is None or not issubclass(kind, OSError):
            return False
        w = self.writer
        w.abort()
        written = sum(t.message_count for t in w._topics.values())
        if value.errno in (errno.ENOSPC, errno.EDQUOT):
            raise DiskFullError(f"disk full: bag {w.folder} closed as it stands after {written} messages "
                                f"(no metadata.yaml); free some space, then run arm_bag_repair {w.folder}") from None
        raise BagWriteError(f"cannot write bag {w.folder}: {value.strerror or value}; closed as it stands "
                       f"after {written} messages (no metadata.yaml)") from None


def write_atomically(path: Path, text: str) -> None:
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
    """The ``rosbag2_bagfile_information`` mapping of a complete bag folder; BagError (one
    line) for a bag being recorded, one that did not finish, or a metadata.yaml that is not one."""
    folder = Path(folder)
    check_not_live(folder)
    path = folder / METADATA_FILE
    if not path.is_file():
        mcaps = sorted(folder.glob("*.mcap")) if folder.is_dir() else []
        advice = repair_hint(mcaps[0]) if mcaps else "it holds no .mcap file"
        raise BagError(f"{folder}: no {METADATA_FILE}; the recording did not finish ({advice})"
                       if mcaps else f"{folder}: no {METADATA_FILE} ({advice})")
    try:
        info = yaml.safe_load(path.read_bytes())
    except (yaml.YAMLError, UnicodeDecodeError, OSError) as e:
        raise BagError(f"{path}: not a rosbag2 metadata file ({_first_line(e)})") from None
    if not isinstance(info, dict) or not isinstance(info.get("rosbag2_bagfile_information"), dict):
        raise BagError(f"{path}: not a rosbag2 metadata file")
    info = info["rosbag2_bagfile_information"]
    files = info.get("relative_file_paths")
    if not isinstance(files, list) or not files or not all(isinstance(f, str) and f for f in files):
        raise BagError(f"{path}: relative_file_paths is not a list of file names")
    for name in files:
        target = (folder / name)
        if Path(name).is_absolute() or ".." in Path(name).parts or not target.is_file():
            raise BagError(f"{path} lists {name!r}, which is not a file of the bag folder")
    return info


def _first_line(e: Exception) -> str:
    return (str(e).strip().splitlines() or [type(e).__name__])[0]


def mcap_file(path: str | os.PathLike) -> Path:
    """The MCAP file of a bag folder (or the file itself when given one); BagError while the
    bag is being recorded."""
    path = Path(path)
    if path.is_file():
        check_not_live(path.parent)
        return path
    if not path.is_dir():
        raise BagError(f"{path}: no such bag folder or MCAP file")
    check_not_live(path)
    if (path / METADATA_FILE).is_file():
        return path / read_metadata(path)["relative_file_paths"][0]
    if (path / f"{path.name}_0.mcap").is_file():
        return path / f"{path.name}_0.mcap"
    candidates = sorted(path.glob("*.mcap"))
    if len(candidates) != 1:
        raise BagError(f"{path}: expected one .mcap file, found {len(candidates)}")
    return candidates[0]


# What the mcap reader raises for bytes that are not a whole, well-formed MCAP file.
READ_ERRORS = (McapError, EOFError, OSError, ValueError, KeyError, IndexError, TypeError, struct.error,
               UnicodeDecodeError, AssertionError, OverflowError, MemoryError)


class BagMessages(dict):
    """topic -> [(log_time_ns, decoded message)], as :func:`read_bag` returns them; ``undecodable``:
    topic -> how many of its messages were left out because their bytes are no message of the
    topic's type (anybody on the domain may publish any bytes on a topic, and the recorder keeps
    what it was sent)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.undecodable: dict[str, int] = {}

    def undecodable_line(self) -> str | None:
        """One line naming what was left out (None if nothing was)."""
        if not self.undecodable:
            return None
        parts = ", ".join(f"{n} on {t}" for t, n in sorted(self.undecodable.items()))
        return f"left out {sum(self.undecodable.values())} message(s) whose bytes do not decode as their topic's type: {parts}"


def channel_decoders(summary, topics=None) -> dict:
    """channel id -> mcap_ros2's decoder of its messages (None for a channel without a ROS 2
    schema), for the channels of an MCAP ``summary`` on ``topics`` (every channel if None)."""
    factory = DecoderFactory()
    return {c.id: factory.decoder_for(c.message_encoding, summary.schemas.get(c.schema_id))
            for c in summary.channels.values() if topics is None or c.topic in topics}


def read_bag(path: str | os.PathLike) -> BagMessages:
    """Every message of a complete bag: topic -> [(log_time_ns, decoded message)] in log-time order.

    Messages are decoded with mcap_ros2 from the bag's own schemas, so float64
    fields come back bit-exact. A message whose bytes do not decode is left out
    and counted (:attr:`BagMessages.undecodable`); the rest of the bag is read.
    """
    mcap_path = mcap_file(path)
    messages = BagMessages()
    try:
        with open(mcap_path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise McapError("no summary section")
            foreign = sorted(f"{c.topic} ({c.message_encoding or 'no encoding'})"
                             for c in summary.channels.values() if c.message_encoding != MESSAGE_ENCODING)
            if foreign:
                raise BagError(f"{mcap_path}: {', '.join(foreign)} "
                               f"{'holds' if len(foreign) == 1 else 'hold'} messages that are not ROS 2 CDR "
                               f"(the only encoding this tool reads); {repair_hint(mcap_path)}")
            for channel in summary.channels.values():
                messages[channel.topic] = []
            decoders = channel_decoders(summary)
            for _, channel, message in reader.iter_messages(log_time_order=True):
                decode = decoders[channel.id]
                if decode is None:
                    raise McapError(f"no ROS 2 schema for {channel.topic}")
                try:
                    decoded = decode(message.data)
                except READ_ERRORS:
                    messages.undecodable[channel.topic] = messages.undecodable.get(channel.topic, 0) + 1
                    continue
                messages[channel.topic].append((message.log_time, decoded))
    except READ_ERRORS as e:
        raise BagError(f"{mcap_path}: cannot read as a complete MCAP file of ROS 2 messages "
                       f"({_first_line(e)}); {repair_hint(mcap_path)}") from None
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
    try:
        return BagInfo(
            folder=Path(path),
            files=list(info["relative_file_paths"]),
            starting_time_ns=int(info["starting_time"]["nanoseconds_since_epoch"]),
            duration_ns=int(info["duration"]["nanoseconds"]),
            message_count=int(info["message_count"]),
            topics={t["topic_metadata"]["name"]: TopicInfo(
                        type=t["topic_metadata"]["type"], message_count=int(t["message_count"]),
                        offered_qos_profiles=t["topic_metadata"].get("offered_qos_profiles") or [])
                    for t in info["topics_with_message_count"]},
            ros_distro=info.get("ros_distro", ""),
        )
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise BagError(f"{Path(path) / METADATA_FILE}: not rosbag2 metadata ({type(e).__name__}: {e})") from None
