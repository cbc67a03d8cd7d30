"""DDS transport for the Unitree low-level topics: one participant on one network interface, raw samples.

Samples are written and taken as serialised bytes (`omniclone.unitree.wire` encodes them) through
cyclonedds' C layer, bypassing its generic Python serialiser; the topics still carry the IDL types of
`omniclone.unitree.idl`, so discovery and type matching with the robot (or Unitree's SDK) are the
standard ones. QoS are cyclonedds' defaults, as the SDK uses (reliable writer, best-effort reader), except that our
readers keep the last 16 samples rather than 1, so that every sample is seen (and a bad one counted).
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Callable

from cyclonedds._clayer import ddspy_take, ddspy_write  # the calls DataWriter.write / DataReader.take make
from cyclonedds.core import DDSException, InstanceState, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

_ANY_SAMPLE = SampleState.Any | ViewState.Any | InstanceState.Any
_READER_DEPTH = 16  # samples kept between two takes: none is lost unseen (every one is checked and counted)
_WAIT_NS = 50_000_000  # reader threads look at their stop flag every 50 ms
_CONFIG = (
    '<CycloneDDS><Domain Id="any"><General><Interfaces>'
    '<NetworkInterface name="{interface}" priority="default" multicast="default"/>'
    "</Interfaces></General></Domain></CycloneDDS>"
)
_domains: dict[int, tuple[str, Domain]] = {}  # a process configures each DDS domain once
_domains_lock = threading.Lock()


class TransportError(RuntimeError):
    """The DDS transport could not be set up (unknown interface, domain already bound elsewhere)."""


def network_interfaces() -> list[str]:
    return [name for _, name in socket.if_nameindex()]


def _domain(domain_id: int, interface: str) -> None:
    if not 0 <= domain_id <= 232:
        raise TransportError(f"DDS domain id must be in 0..232, got {domain_id}")
    with _domains_lock:
        if domain_id in _domains:
            bound = _domains[domain_id][0]
            if bound != interface:
                raise TransportError(
                    f"DDS domain {domain_id} is already bound to interface {bound!r} in this process; cannot also use {interface!r}"
                )
            return
        available = network_interfaces()
        if interface not in available:
            raise TransportError(f"network interface {interface!r} not found; available: {', '.join(available)}")
        try:
            _domains[domain_id] = (interface, Domain(domain_id, _CONFIG.format(interface=interface)))
        except DDSException as exc:
            raise TransportError(f"could not open DDS domain {domain_id} on {interface!r}: {exc}") from exc


class Participant:
    """A DDS participant in `domain_id` bound to `interface` (`lo` for the simulation bridge)."""

    def __init__(self, interface: str = "lo", domain_id: int = 0) -> None:
        _domain(domain_id, interface)
        self.interface = interface
        self.domain_id = domain_id
        self._participant = DomainParticipant(domain_id)
        self._topics: dict[str, Topic] = {}
        self._entities: list = []
        self._subscribers: list[RawSubscriber] = []

    def _topic(self, name: str, idl_type: type) -> Topic:
        if name not in self._topics:
            self._topics[name] = Topic(self._participant, name, idl_type)
        return self._topics[name]

    def publisher(self, topic: str, idl_type: type) -> "RawPublisher":
        pub = RawPublisher(DataWriter(self._participant, self._topic(topic, idl_type)))
        self._entities.append(pub._writer)
        return pub

    def subscriber(self, topic: str, idl_type: type, on_sample: Callable[[bytes], None]) -> "RawSubscriber":
        sub = RawSubscriber(self._participant, self._topic(topic, idl_type), on_sample)
        self._subscribers.append(sub)
        return sub

    def reader(self, topic: str, idl_type: type) -> DataReader:
        """A plain reader nobody takes from (to see who publishes on a topic: `get_matched_publications`)."""
        reader = DataReader(self._participant, self._topic(topic, idl_type))
        self._entities.append(reader)
        return reader

    def close(self) -> None:
        """Stop the reader threads, then delete readers, writers, topics and the participant."""
        for sub in self._subscribers:
            sub.close()
        self._subscribers.clear()
        for entity in [*reversed(self._entities), *self._topics.values(), self._participant]:
            entity.__del__()
        self._entities.clear()
        self._topics.clear()


class RawPublisher:
    def __init__(self, writer: DataWriter) -> None:
        self._writer = writer
        self.written = 0

    def write(self, sample: bytes) -> None:
        ret = ddspy_write(self._writer._ref, sample)
        if ret < 0:
            raise DDSException(ret, f"writing {self._writer.topic.name}")
        self.written += 1

    def matched_subscribers(self) -> int:
        return len(self._writer.get_matched_subscriptions())


class RawSubscriber:
    """Calls `on_sample(bytes)` for every sample, from its own reader thread.

    A thread blocked in a WaitSet rather than a DDS listener: a listener runs inside cyclonedds' delivery
    (holding the reader's lock) and needs the GIL, while a writer in another Python thread of the same
    process holds the GIL and waits for that lock (a deadlock seen with the bridge and robot in one process).
    """

    def __init__(self, participant: DomainParticipant, topic: Topic, on_sample: Callable[[bytes], None]) -> None:
        self._on_sample = on_sample
        self.errors = 0
        self.last_error: str | None = None
        self._reader = DataReader(participant, topic, qos=Qos(Policy.History.KeepLast(_READER_DEPTH)))
        self._condition = ReadCondition(self._reader, _ANY_SAMPLE)
        self._waitset = WaitSet(participant)
        self._waitset.attach(self._condition)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"omniclone-dds-{topic.name}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self._waitset.wait(_WAIT_NS)  # releases the GIL while it waits
            try:
                taken = ddspy_take(self._reader._ref, _ANY_SAMPLE, 16)
                if isinstance(taken, int):
                    raise DDSException(taken, "taking samples")
                for data, info in taken:
                    if info.valid_data:
                        self._on_sample(data)
            except Exception as exc:  # a receive thread never dies on one bad sample
                self.errors += 1
                self.last_error = repr(exc)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for entity in (self._waitset, self._condition, self._reader):
            entity.__del__()

    def matched_publishers(self) -> int:
        return len(self._reader.get_matched_publications())
