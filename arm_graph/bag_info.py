"""``arm_bag_info BAG``: what a bag holds, the counterpart of ``ros2 bag info``.

From the bag's ``metadata.yaml`` (as ``ros2 bag info`` reads it) and its MCAP
summary: the files and their size, the storage and its chunk compression, the
time basis of the log times (``custom_data`` ``time_basis``: simulated time or
wall-clock receive time), start, end and duration, the message count per topic
with its type, serialization format and the QoS its publishers offered, and what
the run was (scenario, controllers, supervisor, mode, period, final status) from
``custom_data``. ``--json`` prints the same as one JSON object.

Exit status 0; 2 (one line) for a path that is not a complete bag.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from .bag import BagError, mcap_file, read_metadata
from .sim_time import RECEIVE_TIME, SIM_TIME, TIME_BASIS_KEY

PROG = "arm_bag_info"
EXAMPLES = """examples:
  arm_bag_info bags/demo
  arm_bag_info bags/demo --json                # the same, one JSON object
"""
# What custom_data says about the run (arm_launch stores these), in the order shown.
RUN_KEYS = ("scenario", "controller", "supervisor", "mode", "control_period", "run_status")
TIME_BASES = {SIM_TIME: "simulated time (/clock and header stamps)",
              RECEIVE_TIME: "wall-clock receive time"}


def _qos(profiles: list) -> list[dict]:
    return [{k: p.get(k) for k in ("reliability", "durability", "history", "depth")} for p in profiles or []]


def _compression(path: Path) -> str:
    """The MCAP chunk compression of the file ('' for none), from its summary's chunk indexes."""
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except (McapError, EOFError, ValueError) as e:
        raise BagError(f"{path}: cannot read as a complete MCAP file ({e})") from e
    if summary is None:
        raise BagError(f"{path}: no MCAP summary; run arm_bag_repair on its bag")
    kinds = sorted({c.compression for c in summary.chunk_indexes} - {""})
    return "+".join(kinds)


def describe(path: str | Path) -> dict:
    """Everything ``arm_bag_info`` shows about the bag at ``path``, as plain data."""
    path = Path(path)
    if not path.is_dir():
        raise BagError(f"{path}: no such bag folder (arm_bag_info reads a bag folder with its metadata.yaml)")
    info = read_metadata(path)
    files = list(info["relative_file_paths"])
    size = sum((path / f).stat().st_size for f in files if (path / f).is_file())
    custom = dict(info.get("custom_data") or {})
    start = info["starting_time"]["nanoseconds_since_epoch"]
    duration = info["duration"]["nanoseconds"]
    basis = custom.get(TIME_BASIS_KEY, "")
    return {
        "bag": str(path),
        "files": files,
        "size_bytes": size,
        "storage_identifier": info["storage_identifier"],
        "compression": _compression(mcap_file(path)),
        "ros_distro": info.get("ros_distro", ""),
        "time_basis": basis,
        "starting_time_ns": start,
        "end_time_ns": start + duration,
        "duration_ns": duration,
        "message_count": info["message_count"],
        "topics": [{"name": t["topic_metadata"]["name"], "type": t["topic_metadata"]["type"],
                    "message_count": t["message_count"],
                    "serialization_format": t["topic_metadata"]["serialization_format"],
                    "offered_qos": _qos(t["topic_metadata"]["offered_qos_profiles"])}
                   for t in info["topics_with_message_count"]],
        "run": {k: custom[k] for k in RUN_KEYS if custom.get(k)},
        "custom_data": custom,
    }


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n} B" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return ""


def _time(ns: int, basis: str) -> str:
    seconds = f"{ns // 10**9}.{ns % 10**9:09d} s"
    if basis == SIM_TIME:
        return f"{seconds} of simulated time"
    return f"{time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime(ns // 10**9))} UTC ({seconds} since 1970)"


def _qos_text(offers: list[dict]) -> str:
    if not offers:
        return "no offered QoS recorded"
    # DDS does not tell a subscriber its publishers' history: rosbag2 stores it as unknown, depth 0.
    return "; ".join(f"{q['reliability']}, {q['durability']}"
                     + (f", {q['history']} {q['depth']}" if q["history"] not in (None, "unknown") else "")
                     for q in offers)


def render(d: dict) -> str:
    """The text ``arm_bag_info`` prints, as ``ros2 bag info`` lays it out."""
    width = 19
    lines = [f"{'Files:':<{width}}{', '.join(d['files'])}",
             f"{'Bag size:':<{width}}{_size(d['size_bytes'])}",
             f"{'Storage id:':<{width}}{d['storage_identifier']}"
             + (f" ({d['compression']} chunk compression)" if d["compression"] else " (uncompressed)"),
             f"{'ROS Distro:':<{width}}{d['ros_distro']}",
             f"{'Time basis:':<{width}}"
             + TIME_BASES.get(d["time_basis"], "not recorded (wall-clock receive time, as rosbag2)"),
             f"{'Duration:':<{width}}{d['duration_ns'] / 1e9:.9f} s",
             f"{'Start:':<{width}}{_time(d['starting_time_ns'], d['time_basis'])}",
             f"{'End:':<{width}}{_time(d['end_time_ns'], d['time_basis'])}",
             f"{'Messages:':<{width}}{d['message_count']}"]
    if d["run"]:
        lines.append(f"{'Run:':<{width}}" + ", ".join(f"{k} {v}" for k, v in d["run"].items()))
    name_width = max((len(t["name"]) for t in d["topics"]), default=0)
    count_width = max((len(str(t["message_count"])) for t in d["topics"]), default=0)
    head = "Topic information: "
    for i, t in enumerate(sorted(d["topics"], key=lambda t: t["name"])):
        lines.append(f"{head if i == 0 else ' ' * len(head)}Topic: {t['name']:<{name_width}} | "
                     f"Type: {t['type']} | Count: {t['message_count']:>{count_width}} | "
                     f"Serialization Format: {t['serialization_format']} | QoS: {_qos_text(t['offered_qos'])}")
    if not d["topics"]:
        lines.append(head + "none")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description="What a bag holds (duration, time basis, storage, size, "
                                 "messages per topic and type, QoS, the run it records), as ros2 bag info.",
                                 epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", help="bag folder (holding metadata.yaml and its .mcap file)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the text")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        d = describe(args.bag)
    except (BagError, OSError, KeyError, TypeError) as e:
        print(f"{PROG}: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    print(json.dumps(d, indent=2) if args.json else render(d))
    return 0


if __name__ == "__main__":
    sys.exit(main())
