"""A copy of a bag that Foxglove's 3D panel can animate: ``/transforms`` and ``/transforms_static`` added.

Foxglove moves a URDF by its transforms. It reads them from
``tf2_msgs/msg/TFMessage`` and equally from ``geometry_msgs/msg/TransformStamped``
messages on any topic; the copy uses the second, one message per transform,
because ``tf2_msgs`` is not a PyPI wheel and rclpy publishes only the types it
can import: so ``arm_bag_play`` plays the copy, transforms included, and
a bridge hands them to a live Foxglove. The topics are not named ``/tf`` and
``/tf_static``, where ROS tools expect TFMessage. Schema and type hash are the
installed ones (:meth:`TopicSpec.for_type`); the CDR comes from ``mcap_ros2``'s
dynamic serialization.

The transforms follow the recorded URDF (``/robot_description``, else the
generator's): for every sample on ``/joint_states``, each moving joint's
parent-link -> child-link transform from Pinocchio's forward kinematics of
that URDF at q_k on ``/transforms``, and the fixed joints once on
``/transforms_static`` (transient local, a history of one per fixed joint).
Each transform carries the header stamp of the ``/joint_states`` message it is
computed from (t_k = k T, as robot_state_publisher stamps a transform with its
JointState's stamp: a viewer looks transforms up by the stamp of the data it
shows) and is logged at that message's log time. ``/tracking_error``
(``sensor_msgs/JointState``: y_d - y as position, its rate as velocity, per
sample) is added for the layout's error plots. Every recorded message is
copied byte for byte; ``metadata.yaml`` is written by :class:`BagWriter`, so
counts and times match the MCAP file.
"""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2._dynamic import serialize_dynamic

from arm_interfaces import topics
from .bag import (READ_ERRORS, BagError, BagExistsError, BagInfo, BagInUseError, BagWriter, NotABagError,
                  OfferedQos, TopicSpec, bag_info, channel_decoders, mcap_file, message_definition, read_metadata,
                  remove_bag, repair_hint, _first_line)

TF = "/transforms"
TF_STATIC = "/transforms_static"
TRACKING_ERROR = "/tracking_error"
TF_TYPE = "geometry_msgs/msg/TransformStamped"
# As tf2_ros's broadcasters offer theirs: dynamic volatile, static latched (the depth of the
# static topic is its number of transforms, so that a late subscriber gets every one).
TF_QOS = OfferedQos(reliability="reliable", durability="volatile", history="keep_last", depth=100)


def _static_qos(transforms: int) -> OfferedQos:
    return OfferedQos(reliability="reliable", durability="transient_local", history="keep_last",
                      depth=max(transforms, 1))


def urdf_joints(urdf: str) -> list[tuple[str, str, str, str]]:
    """(name, type, parent link, child link) of every joint of a URDF, in file order."""
    root = ET.fromstring(urdf)
    return [(j.get("name"), j.get("type"), j.find("parent").get("link"), j.find("child").get("link"))
            for j in root.findall("joint")]


class LinkTransforms:
    """Parent -> child transform of each URDF joint at a joint vector, by Pinocchio's kinematics."""

    def __init__(self, urdf: str):
        import pinocchio as pin

        self._pin = pin
        self.model = pin.buildModelFromXML(urdf)
        self.data = self.model.createData()
        self.joints = urdf_joints(urdf)
        self.moving = [j for j in self.joints if j[1] != "fixed"]
        self.fixed = [j for j in self.joints if j[1] == "fixed"]
        self._frame = {f.name: i for i, f in enumerate(self.model.frames) if str(f.type) == "BODY"}
        self.joint_names = [n for n in self.model.names[1:]]

    def at(self, q, joints) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
        """(parent, child, translation, quaternion x y z w) of ``joints`` at ``q``."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        out = []
        for _, _, parent, child in joints:
            m = self.data.oMf[self._frame[parent]].actInv(self.data.oMf[self._frame[child]])
            quat = pin.Quaternion(m.rotation)
            out.append((parent, child, m.translation.copy(), np.array([quat.x, quat.y, quat.z, quat.w])))
        return out


def _tf_messages(stamp_ns: int, transforms) -> list[dict]:
    """One geometry_msgs/TransformStamped per (parent, child, translation, quaternion)."""
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return [{
        "header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": parent},
        "child_frame_id": child,
        "transform": {"translation": {"x": float(t[0]), "y": float(t[1]), "z": float(t[2])},
                      "rotation": {"x": float(r[0]), "y": float(r[1]), "z": float(r[2]), "w": float(r[3])}}}
        for parent, child, t, r in transforms]


def write_foxglove_bag(source: str | os.PathLike, output: str | os.PathLike, overwrite: bool = False) -> BagInfo:
    """Write bag ``output``: every message of bag ``source`` plus /tf, /tf_static, /tracking_error."""
    source = Path(source)
    metadata = read_metadata(source) if source.is_dir() else {}
    src_mcap = source / metadata["relative_file_paths"][0] if metadata else mcap_file(source)
    out = Path(output).resolve()
    if out == source.resolve() or source.resolve() in out.parents or out in src_mcap.resolve().parents:
        raise BagError("--foxglove must name a new bag folder, not the bag itself or a folder in or around it")
    try:
        with open(src_mcap, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise BagError(f"{src_mcap}: no MCAP summary; run arm_bag_repair on its bag")
            specs = {}
            for channel in summary.channels.values():
                schema = summary.schemas[channel.schema_id]
                specs[channel.id] = TopicSpec(
                    name=channel.topic, type=schema.name,
                    offered_qos_profiles=channel.metadata.get("offered_qos_profiles", ""),
                    type_description_hash=channel.metadata.get("topic_type_hash", ""),
                    definition=schema.data.decode())
            records = []
            states, references, urdf = [], {}, None
            # Only the state, the reference and the URDF are decoded; every message is copied as it is.
            # Bytes that are no message of their topic (anybody may publish them) are copied, not decoded.
            wanted = channel_decoders(summary, (topics.JOINT_STATES, topics.REFERENCE, topics.ROBOT_DESCRIPTION))
            for _, channel, message in reader.iter_messages(log_time_order=True):
                records.append((channel.id, message))
                decode = wanted.get(channel.id)
                if decode is None:
                    continue
                try:
                    decoded = decode(message.data)
                except READ_ERRORS:
                    continue
                if channel.topic == topics.JOINT_STATES:
                    states.append((message.log_time, decoded))
                elif channel.topic == topics.REFERENCE and decoded.points:
                    references.setdefault(_ns(decoded.header.stamp), decoded.points[0])
                elif channel.topic == topics.ROBOT_DESCRIPTION and urdf is None:
                    urdf = decoded.data
    except READ_ERRORS as e:
        raise BagError(f"{src_mcap}: cannot read as a complete MCAP file of ROS 2 messages "
                       f"({_first_line(e)}); {repair_hint(src_mcap)}") from None
    if not states:
        raise BagError(f"{source}: no {topics.JOINT_STATES} messages to compute transforms from")
    if any(s.name in (TF, TF_STATIC, TRACKING_ERROR) for s in specs.values()):
        raise BagError(f"{source} already has {TF}, {TF_STATIC} or {TRACKING_ERROR}")
    from stanford_arm_sim.urdf import stanford_arm_urdf

    try:
        kinematics = LinkTransforms(urdf or stanford_arm_urdf(len(states[0][1].name)))
    except (ValueError, RuntimeError, KeyError, AttributeError, ET.ParseError) as e:
        raise BagError(f"{source}: no usable URDF for the transforms ({type(e).__name__}: {e})") from None
    try:
        return _write(output, overwrite, metadata, specs, records, states, references, kinematics)
    except (BagExistsError, NotABagError, BagInUseError):
        raise   # the output folder was not ours to write: nothing of it was touched
    except (BagError, KeyError, ValueError, IndexError, TypeError, AttributeError) as e:
        # BagWriter closed the output without metadata.yaml (never a complete-looking bag for a
        # failed export); the partial copy is of no use, so it goes too.
        if Path(output).is_dir():
            remove_bag(output)
        if isinstance(e, BagError):
            raise
        raise BagError(f"{source}: cannot export for Foxglove ({type(e).__name__}: {e}); "
                       f"nothing was left at {output}") from None


def _write(output, overwrite, metadata, specs, records, states, references, kinematics) -> BagInfo:
    encode_tf = serialize_dynamic(TF_TYPE, message_definition(TF_TYPE))[TF_TYPE]
    js_type = "sensor_msgs/msg/JointState"
    encode_js = serialize_dynamic(js_type, message_definition(js_type))[js_type]

    with BagWriter(output, overwrite=overwrite, custom_data=metadata.get("custom_data") or {}) as writer:
        for spec in specs.values():
            writer.add_topic(spec)
        for name, qos in ((TF_STATIC, _static_qos(len(kinematics.fixed))), (TF, TF_QOS)):
            writer.add_topic(TopicSpec.for_type(name, TF_TYPE, [qos]))
        writer.add_topic(TopicSpec.for_type(TRACKING_ERROR, js_type, [OfferedQos.from_table(topics.DATA_QOS)]))
        first = states[0][0]
        q0 = np.zeros(kinematics.model.nq)
        for transform in _tf_messages(_ns(states[0][1].header.stamp), kinematics.at(q0, kinematics.fixed)):
            writer.write(TF_STATIC, first, encode_tf(transform))
        added = []
        seen = set()
        for log_time, js in states:
            k_ns = _ns(js.header.stamp)
            if k_ns in seen:   # a re-sent sample: the same pose
                continue
            seen.add(k_ns)
            q = _ordered(js, kinematics.joint_names)
            added += [(log_time, TF, encode_tf(transform))
                      for transform in _tf_messages(k_ns, kinematics.at(q, kinematics.moving))]
            ref = references.get(k_ns)
            if ref is not None:
                error = {"header": {"stamp": {"sec": js.header.stamp.sec, "nanosec": js.header.stamp.nanosec},
                                    "frame_id": ""},
                         "name": list(js.name),
                         "position": [float(a - b) for a, b in zip(ref.positions, js.position)],
                         "velocity": [float(a - b) for a, b in zip(ref.velocities, js.velocity)],
                         "effort": []}
                added.append((log_time, TRACKING_ERROR, encode_js(error)))
        # Merge the added messages into the recorded stream in log-time order.
        i = 0
        for channel_id, message in records:
            while i < len(added) and added[i][0] < message.log_time:
                writer.write(added[i][1], added[i][0], added[i][2])
                i += 1
            writer.write(specs[channel_id].name, message.log_time, message.data,
                         publish_time_ns=message.publish_time, sequence=message.sequence)
        for log_time, topic, data in added[i:]:
            writer.write(topic, log_time, data)
    return bag_info(output)


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _ordered(js, names) -> np.ndarray:
    index = {n: i for i, n in enumerate(js.name)}
    return np.array([js.position[index[n]] for n in names])
