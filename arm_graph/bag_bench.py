"""``python -m arm_graph.bag_bench BAG``: the recorder's storage cost per message, uncompressed and zstd.

The messages of a recorded bag are written again, in their recorded order, by
the recorder's storage core (:class:`arm_graph.bag.BagWriter`, with a
:meth:`~arm_graph.bag.BagWriter.sync` - chunk written, file fsynced - once per
second of recorded time, as the recorder syncs), once per compression and
``--repeat`` times each; it prints the best per-message time (CPU of this
process, the writer's own: chunk compression included) and the size of the
MCAP file. What the recorder's DDS subscription costs per message is the same
with and without compression and is not measured here.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from mcap.reader import make_reader

from .bag import CHUNK_COMPRESSION, BagError, BagWriter, TopicSpec, mcap_file

SYNC_PERIOD_NS = 1_000_000_000


def _recorded(path) -> tuple[list[TopicSpec], list[tuple[str, int, bytes]]]:
    with open(mcap_file(path), "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            raise BagError(f"{path}: no MCAP summary; run arm_bag_repair on its bag")
        specs = [TopicSpec(c.topic, summary.schemas[c.schema_id].name, c.metadata.get("offered_qos_profiles", ""),
                           c.metadata.get("topic_type_hash", ""), summary.schemas[c.schema_id].data.decode())
                 for c in summary.channels.values()]
        messages = [(c.topic, m.log_time, bytes(m.data)) for _, c, m in reader.iter_messages(log_time_order=False)]
    return specs, messages


def write_cost(specs, messages, compression: str, folder: Path) -> tuple[float, int]:
    """(CPU seconds per message, MCAP file size) of writing ``messages`` into a new bag at ``folder``."""
    start = time.process_time()
    with BagWriter(folder, overwrite=folder.exists(), compression=compression) as w:
        for spec in specs:
            w.add_topic(spec)
        last_sync = messages[0][1] if messages else 0
        for topic, log_time, data in messages:
            w.write(topic, log_time, data)
            if log_time - last_sync >= SYNC_PERIOD_NS:
                w.sync()
                last_sync = log_time
    per_message = (time.process_time() - start) / max(len(messages), 1)
    return per_message, mcap_file(folder).stat().st_size


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.bag_bench", description=__doc__.splitlines()[0])
    ap.add_argument("bag", help="a recorded bag folder (e.g. bags/demo from make demo)")
    ap.add_argument("--repeat", type=int, default=5, help="writes per compression; the best is shown (default 5)")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    try:
        specs, messages = _recorded(args.bag)
    except (BagError, OSError) as e:
        print(f"bag_bench: error: {e}", file=sys.stderr)
        return 2
    print(f"{len(messages)} messages of {args.bag}, {args.repeat} writes per compression (best shown)")
    print("| compression | us per message (CPU) | MCAP file |")
    print("|---|---:|---:|")
    with tempfile.TemporaryDirectory(prefix="bag_bench_") as tmp:
        for compression in CHUNK_COMPRESSION:
            runs = [write_cost(specs, messages, compression, Path(tmp) / compression) for _ in range(args.repeat)]
            best = min(r[0] for r in runs)
            print(f"| {compression} | {best * 1e6:.1f} | {runs[0][1] / 1024:.0f} KiB |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
