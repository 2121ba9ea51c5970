"""A copy of a bag that Foxglove's 3D panel can animate: ``/tf`` and ``/tf_static`` added.

Foxglove moves a URDF by its transforms, and ``tf2_msgs`` is not a PyPI
wheel, so they are written here without it: the ``ros2msg`` schema of
``tf2_msgs/msg/TFMessage`` is the standard one (its one-line ``.msg`` text
below, then the installed ``geometry_msgs/TransformStamped`` and its
dependencies, as rosbag2 concatenates them) and the CDR comes from
``mcap_ros2``'s dynamic serialization of that text. Its RIHS01 type hash is
computed as rosidl does (:func:`type_description_hash`).

The transforms follow the recorded URDF (``/robot_description``, else the
generator's): for every sample on ``/joint_states``, each moving joint's
parent-link -> child-link transform from Pinocchio's forward kinematics of
that URDF at q_k on ``/tf``, and the fixed joints once on ``/tf_static``
(transient local). Each ``/tf`` message carries the header stamp of the
``/joint_states`` message it is computed from (t_k = k T, as robot_state_publisher
stamps a transform with its JointState's stamp: a viewer looks transforms up by
the stamp of the data it shows) and is logged at that message's log time.
``/tracking_error``
(``sensor_msgs/JointState``: y_d - y as position, its rate as velocity, per
sample) is added for the layout's error plots. Every recorded message is
copied byte for byte; ``metadata.yaml`` is written by :class:`BagWriter`, so
counts and times match the MCAP file.
"""
from __future__ import annotations

import hashlib
import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory

from arm_interfaces import topics
from .bag import (BagError, BagInfo, BagWriter, OfferedQos, TopicSpec, bag_info, message_definition,
                  read_metadata, serialize_qos_profiles, share_dir, _DEFINITION_SEPARATOR)

TF = "/tf"
TF_STATIC = "/tf_static"
TRACKING_ERROR = "/tracking_error"
TF_TYPE = "tf2_msgs/msg/TFMessage"
# tf2_msgs/msg/TFMessage.msg (ROS 2 Jazzy), the whole file.
TF_MESSAGE_MSG = "geometry_msgs/TransformStamped[] transforms\n"
# What tf2_ros's broadcasters offer: /tf volatile, /tf_static latched.
TF_QOS = OfferedQos(reliability="reliable", durability="volatile", history="keep_last", depth=100)
TF_STATIC_QOS = OfferedQos(reliability="reliable", durability="transient_local", history="keep_last", depth=1)


def tf_message_definition() -> str:
    """The ``ros2msg`` schema text of tf2_msgs/msg/TFMessage, as rosbag2_storage_mcap writes it."""
    return (TF_MESSAGE_MSG + f"\n{_DEFINITION_SEPARATOR}\nMSG: geometry_msgs/TransformStamped\n"
            + message_definition("geometry_msgs/msg/TransformStamped"))


def _hashable(description: dict) -> dict:
    return {"type_name": description["type_name"],
            "fields": [{"name": f["name"], "type": f["type"]} for f in description["fields"]]}


def rihs01(type_description: dict, referenced: list[dict]) -> str:
    """The RIHS01 hash of a type description, as rosidl_generator_type_description computes it:
    SHA-256 of the JSON of the description without default values, referenced types sorted."""
    data = {"type_description": _hashable(type_description),
            "referenced_type_descriptions": [_hashable(t) for t in sorted(referenced, key=lambda t: t["type_name"])]}
    return "RIHS01_" + hashlib.sha256(json.dumps(data, separators=(", ", ": ")).encode()).hexdigest()


def installed_description(type_name: str) -> tuple[dict, list[dict]]:
    """(type description, referenced descriptions) of an installed type, from its ``.json``."""
    package, _, name = type_name.split("/")
    msg = json.loads((share_dir(package) / "msg" / f"{name}.json").read_text())["type_description_msg"]
    return msg["type_description"], msg["referenced_type_descriptions"]


def type_description_hash() -> str:
    """RIHS01 of tf2_msgs/msg/TFMessage: one field, an unbounded sequence of TransformStamped."""
    stamped, referenced = installed_description("geometry_msgs/msg/TransformStamped")
    # type_id 145: FIELD_TYPE_NESTED_TYPE (1) + the unbounded-sequence offset (144).
    description = {"type_name": TF_TYPE, "fields": [{"name": "transforms", "type": {
        "type_id": 145, "capacity": 0, "string_capacity": 0,
        "nested_type_name": "geometry_msgs/msg/TransformStamped"}, "default_value": ""}]}
    return rihs01(description, [stamped, *referenced])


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


def _tf_message(stamp_ns: int, transforms) -> dict:
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return {"transforms": [{
        "header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": parent},
        "child_frame_id": child,
        "transform": {"translation": {"x": float(t[0]), "y": float(t[1]), "z": float(t[2])},
                      "rotation": {"x": float(r[0]), "y": float(r[1]), "z": float(r[2]), "w": float(r[3])}}}
        for parent, child, t, r in transforms]}


def write_foxglove_bag(source: str | os.PathLike, output: str | os.PathLike, overwrite: bool = False) -> BagInfo:
    """Write bag ``output``: every message of bag ``source`` plus /tf, /tf_static, /tracking_error."""
    from stanford_arm_sim.urdf import stanford_arm_urdf

    source = Path(source)
    metadata = read_metadata(source) if source.is_dir() else {}
    src_mcap = source / metadata["relative_file_paths"][0] if metadata else source
    if Path(output).resolve() == source.resolve():
        raise BagError("--foxglove must name a new bag folder, not the bag itself")
    try:
        with open(src_mcap, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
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
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
                records.append((channel.id, message))
                if channel.topic == topics.JOINT_STATES:
                    states.append((message.log_time, decoded))
                elif channel.topic == topics.REFERENCE:
                    references.setdefault(_ns(decoded.header.stamp), decoded.points[0])
                elif channel.topic == topics.ROBOT_DESCRIPTION and urdf is None:
                    urdf = decoded.data
    except (McapError, EOFError, ValueError, KeyError) as e:
        raise BagError(f"{src_mcap}: cannot read as a complete MCAP file ({e})") from e
    if not states:
        raise BagError(f"{source}: no {topics.JOINT_STATES} messages to compute transforms from")
    if any(s.name in (TF, TF_STATIC, TRACKING_ERROR) for s in specs.values()):
        raise BagError(f"{source} already has {TF}, {TF_STATIC} or {TRACKING_ERROR}")
    kinematics = LinkTransforms(urdf or stanford_arm_urdf(len(states[0][1].name)))
    tf_schema = tf_message_definition()
    encode_tf = serialize_dynamic(TF_TYPE, tf_schema)[TF_TYPE]
    js_type = "sensor_msgs/msg/JointState"
    encode_js = serialize_dynamic(js_type, message_definition(js_type))[js_type]
    tf_hash = type_description_hash()

    with BagWriter(output, overwrite=overwrite, custom_data=metadata.get("custom_data") or {}) as writer:
        for spec in specs.values():
            writer.add_topic(spec)
        for name, qos in ((TF_STATIC, TF_STATIC_QOS), (TF, TF_QOS)):
            writer.add_topic(TopicSpec(name=name, type=TF_TYPE, offered_qos_profiles=serialize_qos_profiles([qos]),
                                       type_description_hash=tf_hash, definition=tf_schema))
        writer.add_topic(TopicSpec.for_type(TRACKING_ERROR, js_type, [OfferedQos.from_table(topics.DATA_QOS)]))
        first = states[0][0]
        q0 = np.zeros(kinematics.model.nq)
        writer.write(TF_STATIC, first, encode_tf(_tf_message(_ns(states[0][1].header.stamp),
                                                             kinematics.at(q0, kinematics.fixed))))
        added = []
        seen = set()
        for log_time, js in states:
            k_ns = _ns(js.header.stamp)
            if k_ns in seen:   # a re-sent sample: the same pose
                continue
            seen.add(k_ns)
            q = _ordered(js, kinematics.joint_names)
            added.append((log_time, TF, encode_tf(_tf_message(k_ns, kinematics.at(q, kinematics.moving)))))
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
