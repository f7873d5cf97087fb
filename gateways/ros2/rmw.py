"""rmw_zenoh's wire format, from Python: ROS 2 topics on a Zenoh session, no ROS install.

Reference: ros2/rmw_zenoh ``docs/design.md`` and ``rmw_zenoh_cpp/src/detail/liveliness_utils.cpp``
of the ROS 2 Jazzy release (rmw_zenoh_cpp 0.2.x); Kilted's rmw_zenoh speaks the same format.

* Data key expression: ``<domain_id>/<fully qualified name without the leading slash>/<DDS type
  name>/<type hash>``, e.g. ``0/chatter/std_msgs::msg::dds_::String_/RIHS01_df66...1a18``.
* Payload: the CDR encapsulation header (``00 01 00 00``, little endian) and the XCDR1 body, as
  ``rosbags`` serialises it; the type hash (RIHS01, REP 2011) is ``rosbags``' too, computed from
  the ROS type descriptions of the chosen distribution.
* Attachment of every sample: sequence number (int64 LE), source timestamp (ns since the UNIX
  epoch, int64 LE), GID length (one byte, 16) and the 16-byte publisher GID (``entity_gid``).
* Liveliness tokens (``@ros2_lv/...``) for the node and for each publisher (``MP``) and
  subscription (``MS``), which ``ros2 node list`` / ``ros2 topic list`` read.
* QoS: reliable, keep-last; a ``TRANSIENT_LOCAL`` publisher is a Zenoh advanced publisher with a
  cache of ``depth`` samples, publisher detection and sporadic 500 ms heartbeats, as rmw_zenoh
  declares it.

Humble's rmw_zenoh has no type hashes (``TypeHashNotSupported``) and is not spoken here.
"""

from __future__ import annotations

import itertools
import logging
import re
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import xxhash
import zenoh
from rosbags.typesys import Stores, get_typestore

log = logging.getLogger("wakefield.ros2")

RMW_RELEASE = "rmw_zenoh_cpp 0.2 (ROS 2 Jazzy)"
ADMIN_SPACE = "@ros2_lv"
DISTROS = {"jazzy": Stores.ROS2_JAZZY, "kilted": Stores.ROS2_KILTED}

# rmw/types.h enum values
RELIABLE, BEST_EFFORT = 1, 2
TRANSIENT_LOCAL, VOLATILE = 1, 2
KEEP_LAST, KEEP_ALL = 1, 2

GID_SIZE = 16
_ATTACHMENT = struct.Struct("<qqB")  # sequence number, source timestamp, GID length
ATTACHMENT_SIZE = _ATTACHMENT.size + GID_SIZE  # 33 bytes
HEARTBEAT_PERIOD = 0.5  # s: rmw_zenoh's SAMPLE_MISS_DETECTION_HEARTBEAT_PERIOD (500 ms)

_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def typestore(distro: str = "jazzy") -> Any:
    """The ``rosbags`` type store of a ROS 2 distribution (``jazzy`` or ``kilted``)."""
    try:
        return get_typestore(DISTROS[distro])
    except KeyError:
        raise ValueError(
            f"ROS 2 distribution {distro!r}: expected one of {sorted(DISTROS)}"
        ) from None


def check_name(name: str, what: str = "topic") -> str:
    """A fully qualified ROS 2 name: ``/`` then tokens of ``[A-Za-z_][A-Za-z0-9_]*`` joined by
    ``/``, no ``__``, no trailing ``/`` (design.ros2.org, "Topic and Service names"); a namespace
    may be ``/`` alone."""
    ok = name == "/" or (
        name.startswith("/")
        and "__" not in name
        and all(_TOKEN.match(t) for t in name[1:].split("/"))
    )
    if not ok:
        raise ValueError(f"ROS 2 {what} name {name!r}: expected /token[/token...] of [A-Za-z0-9_]")
    return name


def ros_token(name: str) -> str:
    """A Wakefield name (``[A-Za-z0-9_-]+``) as a ROS 2 name token: ``-`` becomes ``_``, repeated
    underscores collapse, a leading digit gets an ``_`` in front."""
    t = re.sub(r"_+", "_", name.replace("-", "_"))
    if t and t[0].isdigit():
        t = "_" + t
    if not _TOKEN.match(t):
        raise ValueError(f"name {name!r} has no ROS 2 equivalent ([A-Za-z_][A-Za-z0-9_]*)")
    return t


def mangle(name: str) -> str:
    """rmw_zenoh's ``mangle_name``: every ``/`` becomes ``%``."""
    return name.replace("/", "%")


@dataclass(frozen=True)
class Qos:
    """The QoS settings rmw_zenoh encodes in a liveliness token (deadline, lifespan and
    liveliness stay at their defaults: infinite, infinite, automatic)."""

    reliability: int = RELIABLE
    durability: int = VOLATILE
    history: int = KEEP_LAST
    depth: int = 42  # rmw_zenoh's default depth

    def keyexpr(self) -> str:
        """rmw_zenoh's ``qos_to_keyexpr``: each field that differs from rmw_zenoh's default
        (reliable, volatile, keep-last 42, infinite durations, automatic liveliness) is written,
        the others left empty: ``<rel>:<dur>:<hist>,<depth>:<dl_s>,<dl_ns>:<ls_s>,<ls_ns>:<lv>,
        <lv_s>,<lv_ns>``.  Keep-last 10, otherwise default: ``::,10:,:,:,,``."""
        d = DEFAULT_QOS

        def f(v: int, dv: int) -> str:
            return "" if v == dv else str(v)

        return (
            f"{f(self.reliability, d.reliability)}:{f(self.durability, d.durability)}:"
            f"{f(self.history, d.history)},{f(self.depth, d.depth)}:,:,:,,"
        )


DEFAULT_QOS = Qos()


def dds_type_name(ros_type: str) -> str:
    """``std_msgs/msg/String`` -> ``std_msgs::msg::dds_::String_`` (the DDS name of the type)."""
    parts = ros_type.split("/")
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"ROS 2 type {ros_type!r}: expected package/msg/Name")
    pkg, kind, name = parts
    return f"{pkg}::{kind}::dds_::{name}_"


@dataclass(frozen=True)
class RosType:
    """A message type as the wire names it: ROS name, DDS name and RIHS01 type hash."""

    name: str
    dds_name: str
    hash: str

    @classmethod
    def of(cls, store: Any, name: str) -> RosType:
        if name not in store.types:
            raise ValueError(f"ROS 2 type {name!r} is not in the rosbags type store")
        return cls(name=name, dds_name=dds_type_name(name), hash=store.hash_rihs01(name))


def topic_keyexpr(domain_id: int, topic: str, rtype: RosType) -> str:
    """Data key expression of a topic: ``<domain>/<name without leading />/<dds type>/<hash>``."""
    return f"{int(domain_id)}/{check_name(topic).strip('/')}/{rtype.dds_name}/{rtype.hash}"


@dataclass(frozen=True)
class NodeInfo:
    domain_id: int
    zid: str  # the Zenoh session id, as Zenoh prints it
    node_id: int
    namespace: str  # "/" or "/ns"
    name: str
    enclave: str = "/"


def node_token(node: NodeInfo) -> str:
    """``@ros2_lv/<domain>/<zid>/<node_id>/<node_id>/NN/<enclave>/<namespace>/<node_name>``,
    each of the last three mangled (``/`` -> ``%``)."""
    return (
        f"{ADMIN_SPACE}/{node.domain_id}/{node.zid}/{node.node_id}/{node.node_id}/NN/"
        f"{mangle(node.enclave)}/{mangle(node.namespace)}/{mangle(node.name)}"
    )


def endpoint_token(
    node: NodeInfo, entity_id: int, kind: str, topic: str, rtype: RosType, qos: Qos
) -> str:
    """``@ros2_lv/<domain>/<zid>/<node_id>/<entity_id>/<MP|MS>/<enclave>/<namespace>/<node>/
    <mangled topic>/<dds type>/<type hash>/<qos>``."""
    if kind not in ("MP", "MS"):
        raise ValueError(f"entity kind {kind!r}: expected MP (publisher) or MS (subscription)")
    return (
        f"{ADMIN_SPACE}/{node.domain_id}/{node.zid}/{node.node_id}/{entity_id}/{kind}/"
        f"{mangle(node.enclave)}/{mangle(node.namespace)}/{mangle(node.name)}/"
        f"{mangle(check_name(topic))}/{rtype.dds_name}/{rtype.hash}/{qos.keyexpr()}"
    )


def entity_gid(token: str) -> bytes:
    """The 16-byte GID of an entity, as rmw_zenoh derives it from the entity's liveliness key
    expression: its XXH3-128 (seed 0), the low 64 bits then the high 64, each little-endian
    (``liveliness_utils.cpp``, the ``Entity`` constructor)."""
    return xxhash.xxh3_128_intdigest(token.encode()).to_bytes(GID_SIZE, "little")


@dataclass(frozen=True)
class Attachment:
    """The per-sample attachment of rmw_zenoh (design document, "Publishers")."""

    sequence_number: int
    source_timestamp: int  # ns since the UNIX epoch
    gid: bytes

    def encode(self) -> bytes:
        if len(self.gid) != GID_SIZE:
            raise ValueError(f"publisher GID of {len(self.gid)} bytes, expected {GID_SIZE}")
        return _ATTACHMENT.pack(self.sequence_number, self.source_timestamp, GID_SIZE) + self.gid

    @classmethod
    def decode(cls, raw: bytes) -> Attachment:
        """Parse an attachment; ``ValueError`` names what is wrong."""
        if len(raw) != ATTACHMENT_SIZE:
            raise ValueError(f"attachment of {len(raw)} bytes, expected {ATTACHMENT_SIZE}")
        seq, ts, n = _ATTACHMENT.unpack_from(raw)
        if n != GID_SIZE:
            raise ValueError(f"attachment GID length {n}, expected {GID_SIZE}")
        return cls(seq, ts, bytes(raw[_ATTACHMENT.size :]))


class Rejected(Exception):  # noqa: N818 - a verdict, not a failure of the gateway
    """Raised by a subscription callback for a message it refuses; ``reason`` is counted."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class RosNode:
    """One ROS 2 node on a Zenoh session: its liveliness token, its publishers and subscriptions.

    Node and entity ids come from one counter, as in rmw_zenoh's context (node 0, entities 1...).
    """

    def __init__(
        self,
        session: zenoh.Session,
        *,
        store: Any,
        domain_id: int = 0,
        name: str = "wakefield",
        namespace: str = "/",
    ) -> None:
        if not _TOKEN.match(name):
            raise ValueError(f"ROS 2 node name {name!r}: expected [A-Za-z_][A-Za-z0-9_]*")
        check_name(namespace, "namespace")
        self.session, self.store = session, store
        self._ids = itertools.count()
        self.info = NodeInfo(
            domain_id=int(domain_id),
            zid=str(session.info.zid()),
            node_id=next(self._ids),
            namespace=namespace,
            name=name,
        )
        self.token_key = node_token(self.info)
        self.token = session.liveliness().declare_token(self.token_key)
        self.entities: list[RosPublisher | RosSubscription] = []

    def rtype(self, name: str) -> RosType:
        return RosType.of(self.store, name)

    def publisher(self, topic: str, type_name: str, qos: Qos | None = None) -> RosPublisher:
        pub = RosPublisher(self, topic, self.rtype(type_name), qos or Qos(depth=10))
        self.entities.append(pub)
        return pub

    def subscription(
        self,
        topic: str,
        type_name: str,
        callback: Callable[[Any, Attachment], None],
        *,
        on_reject: Callable[[str, str], None],
        qos: Qos | None = None,
    ) -> RosSubscription:
        sub = RosSubscription(
            self, topic, self.rtype(type_name), callback, on_reject, qos or Qos(depth=10)
        )
        self.entities.append(sub)
        return sub

    def next_id(self) -> int:
        return next(self._ids)

    def close(self) -> None:
        for e in reversed(self.entities):
            e.close()
        self.entities = []
        if self.token is not None:
            self.token.undeclare()
            self.token = None


class RosPublisher:
    """A ROS 2 publisher: Zenoh (advanced) publisher, ``MP`` token, attachment per sample."""

    def __init__(self, node: RosNode, topic: str, rtype: RosType, qos: Qos) -> None:
        self.node, self.topic, self.rtype, self.qos = node, check_name(topic), rtype, qos
        self.entity_id = node.next_id()
        self.token_key = endpoint_token(node.info, self.entity_id, "MP", topic, rtype, qos)
        self.gid = entity_gid(self.token_key)
        self.key = topic_keyexpr(node.info.domain_id, topic, rtype)
        s = node.session
        reliability = (
            zenoh.Reliability.RELIABLE
            if qos.reliability == RELIABLE
            else zenoh.Reliability.BEST_EFFORT
        )
        # rmw_zenoh: DROP under congestion, BLOCK only for reliable keep-all
        cc = (
            zenoh.CongestionControl.BLOCK
            if qos.reliability == RELIABLE and qos.history == KEEP_ALL
            else zenoh.CongestionControl.DROP
        )
        if qos.durability == TRANSIENT_LOCAL:
            import zenoh.ext as zext

            miss = (
                zext.MissDetectionConfig(sporadic_heartbeat=HEARTBEAT_PERIOD)
                if qos.reliability == RELIABLE
                else None
            )
            self.pub: Any = zext.declare_advanced_publisher(
                s, self.key, congestion_control=cc, reliability=reliability,
                cache=zext.CacheConfig(max_samples=qos.depth), sample_miss_detection=miss,
                publisher_detection=True,
            )  # fmt: skip
        else:
            self.pub = s.declare_publisher(self.key, congestion_control=cc, reliability=reliability)
        self.token: Any = s.liveliness().declare_token(self.token_key)
        self.lock = threading.Lock()
        self.sequence_number = 1  # rmw_zenoh starts at 1
        self.published = 0

    def serialize(self, msg: Any) -> bytes:
        return bytes(self.node.store.serialize_cdr(msg, self.rtype.name, little_endian=True))

    def publish(self, msg: Any) -> None:
        payload = self.serialize(msg)
        with self.lock:
            att = Attachment(self.sequence_number, time.time_ns(), self.gid)
            self.sequence_number += 1
            self.pub.put(payload, attachment=att.encode())
            self.published += 1

    def close(self) -> None:
        if self.token is not None:
            self.token.undeclare()
            self.token = None
        if self.pub is not None:
            self.pub.undeclare()
            self.pub = None


class RosSubscription:
    """A ROS 2 subscription: ``MS`` token and a Zenoh subscriber on the topic with any type and
    hash, so that samples of another type or hash are seen, refused and counted.

    Every sample goes through the checks in order: type name and hash in the key expression
    (``wrong_type``), attachment present (``no_attachment``) and well formed
    (``bad_attachment``), CDR decodes to the type (``bad_cdr``); then ``callback(msg,
    attachment)``, which may raise ``Rejected(reason)``.  ``on_reject(topic, reason)`` counts.
    """

    def __init__(
        self,
        node: RosNode,
        topic: str,
        rtype: RosType,
        callback: Callable[[Any, Attachment], None],
        on_reject: Callable[[str, str], None],
        qos: Qos,
    ) -> None:
        self.node, self.topic, self.rtype, self.qos = node, check_name(topic), rtype, qos
        self.callback, self.on_reject = callback, on_reject
        self.entity_id = node.next_id()
        self.token_key = endpoint_token(node.info, self.entity_id, "MS", topic, rtype, qos)
        self.key = topic_keyexpr(node.info.domain_id, topic, rtype)
        self.prefix = f"{node.info.domain_id}/{self.topic.strip('/')}/"
        s = node.session
        self.sub: Any = s.declare_subscriber(f"{self.prefix}*/*", self._on_sample)
        self.token: Any = s.liveliness().declare_token(self.token_key)
        self.received = 0

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            if str(sample.key_expr) != self.key:
                raise Rejected("wrong_type")
            if sample.attachment is None:
                raise Rejected("no_attachment")
            try:
                att = Attachment.decode(sample.attachment.to_bytes())
            except ValueError as exc:
                raise Rejected("bad_attachment") from exc
            try:
                msg = self.node.store.deserialize_cdr(sample.payload.to_bytes(), self.rtype.name)
            except Exception as exc:  # rosbags raises SerdeError (and others on odd input)
                raise Rejected("bad_cdr") from exc
            self.callback(msg, att)
            self.received += 1
        except Rejected as r:
            self.on_reject(self.topic, r.reason)
        except Exception:  # a bug in a callback must not take the subscription down
            log.exception("ROS 2 subscription %s: callback failed", self.topic)
            self.on_reject(self.topic, "error")

    def close(self) -> None:
        if self.token is not None:
            self.token.undeclare()
            self.token = None
        if self.sub is not None:
            self.sub.undeclare()
            self.sub = None
