r"""The loopback plant's UDP protocol (``nrftc serve-plant``) and :class:`LoopbackRobot`, its client.

Every datagram starts with a 4-byte magic and a ``uint16`` protocol version (:data:`VERSION`); all fields are
little-endian, arrays are ``float64``. Sizes: nq, nv (the arm), m (the task dimension).

=========  ===========================  ==========================================================================
datagram   direction                    layout
=========  ===========================  ==========================================================================
hello      loop -> plant                ``<4sHHIII`` (20 bytes): ``b"NRFH"``, version, flags (0), nq, nv, m
welcome    plant -> loop                ``<4sHHIIIQ`` (28 bytes): ``b"NRFW"``, version, flags, the plant's nq, nv,
                                        m, the session's nonce (0: no session started)
state      plant -> loop, every tick    ``<4sHHIIIIqdQ`` + ``<8I`` (80 bytes): ``b"NRFS"``, version, status, seq,
                                        late, lost, dropped, t_ns, t, nonce, then the plant's rejection counts
                                        (:data:`REJECTION_KINDS`, in that order); then q (nq), v (nv),
                                        tau_measured (nv), f (m)
command    loop -> plant                ``<4sHHIIqqQ`` (40 bytes): ``b"NRFC"``, version, flags, seq, number,
                                        t_ns, echo_ns, nonce; then tau (nv)
=========  ===========================  ==========================================================================

A hello whose sizes and version fit starts a session, unless one is live: the plant draws a random 64-bit
nonce (:mod:`secrets`), welcomes the hello's sender with it, resets its state to the experiment's start and its
tick counter to 0, and streams states to that sender (address and port) only. A hello of other sizes gets the
welcome (the plant's sizes, nonce 0) and starts nothing; a hello of another version gets the 20 bytes every
version's welcome starts with (its own version: the client says which). During a live session a hello never
restarts it: from the session's sender it gets the same welcome again (a lost welcome), from anyone else a
welcome with :data:`WELCOME_BUSY` set and nonce 0 (at most one such answer per tick), counted as a refused
hello. A session ends on a stop command, or ``idle`` (2 s) without a command it accepted; the plant then waits
for a hello.

A command is accepted only from the session's sender, of this version, with the session's nonce, with a
``number`` above every number accepted before (a replayed, duplicated or reordered datagram is refused), for a
state already sent (``seq`` below the plant's tick; not below the newest accepted command's ``seq``) and with a
finite torque; anything else is dropped, counted by kind (:data:`REJECTION_KINDS`) and logged (the first
:data:`~nrftc.hw.plant_server.LOG_FIRST` of each kind per session), and the plant holds the last good torque.
The state carries the counts, so the loop's ``stats()`` reports them. The loop, in turn, accepts a state only of
the exact size for the welcome's nq, nv, m, of this magic and version, with the session's nonce; the loop's
monitor (:mod:`nrftc.hw.loop`) checks its ``seq``.

The nonce and the sender check keep other processes from driving the plant (they cannot read loopback
traffic, and cannot send from the session's port); they are no defence against someone on the path who reads
the datagrams: the protocol is not authenticated (no cryptography), so ``serve-plant`` listens on loopback only
unless ``--allow-remote``. An HMAC over each datagram would meet that, for a key file both processes share and
about 12 us a cycle (as much as the law); on one machine the nonce is what is needed (``docs/hardware.md``, "Who
can drive the plant").

``seq`` of a state counts the plant's ticks since the hello; ``t`` [s] is its simulated time (``seq * period``);
``t_ns`` its ``time.monotonic_ns()`` at sending; ``status`` is
:data:`~nrftc.simulation.port.STATUS_OK`, ``STATUS_WATCHDOG`` or ``STATUS_STOPPED``; ``late``, ``lost`` and
``dropped`` are the plant's counts so far (commands that came after their tick, commands never received,
datagrams its fault injector dropped). A command answers the state whose ``seq`` it carries (``echo_ns`` is
that state's ``t_ns``); ``number`` counts the session's commands from 1; ``flags`` bit 0 (:data:`FLAG_STOP`)
ends the session.
"""

from __future__ import annotations

import contextlib
import secrets
import select
import socket
import struct
import time

import numpy as np

from ..simulation.port import STATUS_OK, RobotSilent, State

VERSION = 2
HELLO = struct.Struct("<4sHHIII")
WELCOME = struct.Struct("<4sHHIIIQ")
STATE = struct.Struct("<4sHHIIIIqdQ")
REJECTIONS = struct.Struct("<8I")
COMMAND = struct.Struct("<4sHHIIqqQ")
MAGIC_HELLO, MAGIC_WELCOME, MAGIC_STATE, MAGIC_COMMAND = b"NRFH", b"NRFW", b"NRFS", b"NRFC"
#: command flag: end the session (the plant goes back to waiting for a hello, holding zero torque plus damping)
FLAG_STOP = 1
#: welcome flag: the plant serves another session; nothing started (say hello again later)
WELCOME_BUSY = 1
#: what the plant refuses, counted per session in this order (the state's rejection counts):
#: ``bad`` a datagram of another size or magic; ``foreign`` a command from another sender than the session's;
#: ``refused_hellos`` a hello from another sender during a live session; ``wrong_version`` a command of another
#: version; ``wrong_nonce`` a command without the session's nonce; ``replayed`` a command whose number is not
#: above the last accepted one's, or that answers an older state than it (a replay, duplicate or reordering);
#: ``future`` a command for a state not sent yet; ``non_finite`` a command with a NaN or infinite torque
REJECTION_KINDS = ("bad", "foreign", "refused_hellos", "wrong_version", "wrong_nonce", "replayed", "future",
                   "non_finite")  # fmt: skip
#: byte offsets in a state datagram: seq, the nonce, the rejection counts, the arrays
_SEQ_AT, _NONCE_AT, _REJECTIONS_AT, _ARRAYS_AT = 8, STATE.size - 8, STATE.size, STATE.size + REJECTIONS.size
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")

_now = time.monotonic_ns


class ProtocolError(ValueError):
    """A datagram of the wrong size, magic or version, or a plant of other sizes than the controller's."""


def new_nonce() -> int:
    """A session's nonce: 64 random bits from :mod:`secrets` (never 0: 0 means "no session")."""
    while True:
        if nonce := secrets.randbits(64):
            return nonce


class StateCodec:
    """A state datagram's buffer with array views: fill the views, then :meth:`pack` the header.

    Args:
        nq, nv, m: the sizes.

    Attributes:
        buf: the datagram (``80 + 8 (nq + 2 nv + m)`` bytes); q (nq,), v (nv,), tau (nv,), f (m,): views.
        size: the datagram's length [bytes].
    """

    def __init__(self, nq: int, nv: int, m: int):
        self.nq, self.nv, self.m = nq, nv, m
        self.size = _ARRAYS_AT + 8 * (nq + 2 * nv + m)
        self.buf = bytearray(self.size)
        o = _ARRAYS_AT
        self.q = np.frombuffer(self.buf, "<f8", nq, o)
        self.v = np.frombuffer(self.buf, "<f8", nv, o + 8 * nq)
        self.tau = np.frombuffer(self.buf, "<f8", nv, o + 8 * (nq + nv))
        self.f = np.frombuffer(self.buf, "<f8", m, o + 8 * (nq + 2 * nv))

    def pack(self, status: int, seq: int, late: int, lost: int, dropped: int, t_ns: int, t: float, nonce: int,
             rejected: tuple[int, ...] = (0,) * len(REJECTION_KINDS)) -> bytearray:  # fmt: skip
        """Write the header and the rejection counts (8,) (the arrays are already in place); return :attr:`buf`."""
        STATE.pack_into(self.buf, 0, MAGIC_STATE, VERSION, status, seq, late, lost, dropped, t_ns, t, nonce)
        REJECTIONS.pack_into(self.buf, _REJECTIONS_AT, *rejected)
        return self.buf

    def header(self, nbytes: int) -> tuple:
        """The received header ``(magic, version, status, seq, late, lost, dropped, t_ns, t, nonce)``.

        Raises:
            ProtocolError: a datagram of another size, magic or version.
        """
        if nbytes != self.size:
            raise ProtocolError(f"state datagram of {nbytes} bytes: expected {self.size}")
        head = STATE.unpack_from(self.buf, 0)
        if head[0] != MAGIC_STATE or head[1] != VERSION:
            raise ProtocolError(f"not a version {VERSION} state datagram (magic {head[0]!r}, version {head[1]})")
        return head

    def rejected(self) -> dict[str, int]:
        """The plant's rejection counts in :attr:`buf`, by kind (:data:`REJECTION_KINDS`)."""
        return dict(zip(REJECTION_KINDS, REJECTIONS.unpack_from(self.buf, _REJECTIONS_AT), strict=True))


class CommandCodec:
    """A command datagram's buffer with its torque view (nv,) :attr:`tau`; :attr:`size` its length [bytes]."""

    def __init__(self, nv: int):
        self.nv = nv
        self.size = COMMAND.size + 8 * nv
        self.buf = bytearray(self.size)
        self.tau = np.frombuffer(self.buf, "<f8", nv, COMMAND.size)

    def pack(self, flags: int, seq: int, number: int, t_ns: int, echo_ns: int, nonce: int) -> bytearray:
        """Write the header (the torque is already in :attr:`tau`); return :attr:`buf`."""
        COMMAND.pack_into(self.buf, 0, MAGIC_COMMAND, VERSION, flags, seq, number, t_ns, echo_ns, nonce)
        return self.buf


def check_host(host: str, allow_remote: bool = False, option: str = "--host") -> str:
    """The IPv4 address of ``host``, which must be a loopback address (127.0.0.0/8) unless ``allow_remote``.

    Raises:
        ValueError: an unknown host, or one that is not a loopback address (the message names ``option`` and
            ``--allow-remote``).
    """
    try:
        addr = socket.gethostbyname(host)
    except (OSError, UnicodeError) as err:
        raise ValueError(f"{option} {host!r}: unknown host ({err})") from err
    if not allow_remote and not addr.startswith("127."):
        raise ValueError(
            f"{option} {host!r}: {addr} is not a loopback address (pass --allow-remote to use it: the plant's "
            "protocol is not authenticated)"
        )
    return addr


def parse_address(text: str, allow_remote: bool = False) -> tuple[str, int]:
    """``HOST:PORT`` -> (host, port); only loopback hosts unless ``allow_remote``.

    Raises:
        ValueError: not HOST:PORT, a port outside 1..65535, or a host that is not a loopback address.
    """
    host, sep, port_s = text.rpartition(":")
    if not sep or not host or not port_s.isdigit() or not 0 < int(port_s) < 65536:
        raise ValueError(f"--connect {text!r}: expected HOST:PORT with a port in 1..65535")
    return check_host(host, allow_remote, f"--connect {text!r}: host"), int(port_s)


#: how long every hello may come back "port unreachable" before :meth:`LoopbackRobot.connect` gives up [s]
REFUSED_FOR = 1.0
#: how often :meth:`LoopbackRobot.connect` says hello until it is welcomed [s]
HELLO_EVERY = 0.1
_HINT = (
    "start one there first (`nrftc serve-plant CONFIG --port {port}`, CONFIG the experiment YAML), or drop "
    "--connect: `nrftc hw run` then starts its own loopback plant"
)
_BUSY_HINT = (
    "it takes a new session once that one ends (its stop, or 2 s without a command); or start another plant "
    "(`nrftc serve-plant CONFIG --port PORT`), or drop --connect: `nrftc hw run` then starts its own"
)


class LoopbackRobot:
    """:class:`~nrftc.simulation.port.RobotInterface` on the ``serve-plant`` protocol (the plant owns the clock).

    It accepts a state datagram only of the exact size for the welcome's nq, nv, m, of this magic and version,
    with the session's nonce; anything else is counted (:meth:`stats`) and ignored. Of the states queued at a
    read the one with the highest ``seq`` wins (as libfranka takes the newest message id); the loop's monitor
    checks the sequence across reads.

    Args:
        address: the plant's (host, port).
        nq, nv, m: the controller's sizes (checked against the plant's welcome).
        period: the control period [s].
        timeout: how long :meth:`read` waits for a new state before :class:`RobotSilent` [s].
        connect_timeout: how long :meth:`connect` waits for the welcome and the first state [s].
        spin: how long before and after a state is due :meth:`read` polls without sleeping [s] (0, the default:
            always block in ``poll``; on a loaded machine without real-time priority, blocking measured better: a
            process that sleeps is woken first by the kernel's fair scheduler).

    Attributes:
        nonce: the session's nonce from the welcome (0 before :meth:`connect`).
        rejected_states: states ignored, by kind: ``size`` (another length), ``header`` (another magic or
            version), ``session`` (another nonce).
    """

    owns_clock = True

    def __init__(
        self,
        address: tuple[str, int],
        nq: int,
        nv: int,
        m: int,
        period: float,
        timeout: float = 0.01,
        connect_timeout: float = 10.0,
        spin: float = 0.0,
    ):
        self.address = address
        self.nq, self.nv, self.m = nq, nv, m
        self.period = float(period)
        self.timeout_ns = round(timeout * 1e9)
        self.period_ns = round(period * 1e9)
        self.spin_ns = round(spin * 1e9)
        self.connect_timeout = float(connect_timeout)
        self.rx = StateCodec(nq, nv, m)
        self.tx = CommandCodec(nv)
        self.state = State(0.0, self.rx.q, self.rx.v, self.rx.tau, STATUS_OK, 0, self.rx.f, 0)
        self.plant_counts = (0, 0, 0)  # the plant's (late, lost, dropped) from the newest state
        self.rejected_states = {"size": 0, "header": 0, "session": 0}
        self.nonce = 0
        self._number = 0  # the last command's number
        self._echo = 0
        self._sock: socket.socket | None = None
        self._poll = select.poll()
        self._mv = memoryview(self.rx.buf)
        self._in = bytearray(self.rx.size + 1)  # one byte more: a longer datagram shows as longer, not cut to fit
        self._in_mv = memoryview(self._in)
        self._nonce_b = bytes(8)  # the nonce as the datagrams carry it
        self._head = MAGIC_STATE + VERSION.to_bytes(2, "little")

    def connect(self) -> State:
        """Say hello (every :data:`HELLO_EVERY` s) until the plant welcomes; check its sizes; return the first
        state.

        Raises:
            RobotSilent: no welcome (or no first state) within ``connect_timeout``, or the plant busy with another
                session all that time.
            ProtocolError: the plant's nq, nv, m or protocol version differ from the controller's.
        """
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.connect(self.address)  # a connected socket: the kernel passes only the plant's datagrams
        sock.setblocking(False)
        self._sock = sock
        self._poll.register(sock, select.POLLIN)
        hello = HELLO.pack(MAGIC_HELLO, VERSION, 0, self.nq, self.nv, self.m)
        start = time.monotonic()
        end = start + self.connect_timeout
        reply = bytearray(64)
        refused: float | None = None  # since when every datagram came back "port unreachable"
        busy, next_hello = False, start
        while (now := time.monotonic()) < end:
            if refused is not None and now - refused >= REFUSED_FOR:
                what = f"nothing listens at {self._where()} (UDP port unreachable)"
                raise RobotSilent(now - start, what, self._hint())
            if now >= next_hello:
                next_hello = now + HELLO_EVERY
                try:
                    sock.send(hello)
                except ConnectionRefusedError:  # the plant not bound yet: retry (for REFUSED_FOR at most)
                    refused = now if refused is None else refused
            if self._poll.poll(max(1, round(1e3 * (min(next_hello, end) - now)))):
                try:
                    n = sock.recv_into(reply)
                except ConnectionRefusedError:
                    refused = now if refused is None else refused
                    continue
                except BlockingIOError:
                    continue
                refused = None
                if n < HELLO.size or reply[:4] != MAGIC_WELCOME:
                    continue  # a state of a session not ours yet, or garbage
                _, version, flags, nq, nv, m = HELLO.unpack_from(reply)
                if (nq, nv, m) != (self.nq, self.nv, self.m) or version != VERSION:
                    self.stop()
                    raise ProtocolError(
                        f"the plant has nq, nv, m = {nq}, {nv}, {m} (protocol {version}); the controller "
                        f"{self.nq}, {self.nv}, {self.m} (protocol {VERSION}): is it serving the same config?"
                    )
                if n != WELCOME.size:
                    continue  # not a welcome of this version's layout
                if flags & WELCOME_BUSY:
                    busy = True
                    continue
                self.nonce = WELCOME.unpack_from(reply)[6]
                self._nonce_b = _U64.pack(self.nonce)
                self._number = 0
                saved, self.timeout_ns = self.timeout_ns, round(1e9 * max(0.0, end - time.monotonic()))
                try:
                    return self.read()
                finally:
                    self.timeout_ns = saved
        if busy:
            raise RobotSilent(self.connect_timeout, f"the plant at {self._where()} is busy with another session",
                              _BUSY_HINT)  # fmt: skip
        raise RobotSilent(self.connect_timeout, f"no welcome from the plant at {self._where()}", self._hint())

    def _where(self) -> str:
        return f"{self.address[0]}:{self.address[1]}"

    def _hint(self) -> str:
        """What to do when no plant answers: serve one on this port (or let ``hw run`` start its own)."""
        return _HINT.format(port=self.address[1])

    def read(self) -> State:
        """Wait for the next state (at most the timeout), take the newest queued one; return :attr:`state`.

        It sleeps until ``spin`` before the state is due (the last one's arrival plus a period), then polls without
        blocking until ``spin`` after it (a process already running sees the datagram at once; a sleeping one
        waits for the scheduler), then blocks in ``poll`` until the timeout.

        Raises:
            RobotSilent: no valid state datagram within the timeout.
        """
        sock = self._sock
        assert sock is not None, "connect() first"
        now = _now()
        end = now + self.timeout_ns
        due = self.state.received_ns + self.period_ns
        spin = self.spin_ns
        if spin and self.state.received_ns and due - spin > now:
            time.sleep((due - spin - now) * 1e-9)
        while True:
            now = _now()  # before the drain: a state that came by then is seen, however late this process runs
            if self._drain(sock):
                break
            if now >= end:
                raise RobotSilent(self.timeout_ns * 1e-9, "no state from the plant" + self._ignored())
            if not (spin and now < due + spin):
                self._poll.poll(max(1, (end - now) // 1_000_000))
        now = _now()
        _, _, status, seq, late, lost, dropped, t_ns, t, _ = STATE.unpack_from(self.rx.buf)
        st = self.state
        st.t, st.status, st.seq, st.received_ns = t, status, seq, now
        self.plant_counts = (late, lost, dropped)
        self._echo = t_ns
        return st

    def _ignored(self) -> str:
        """`` (N states ignored: ...)`` when states came that were not valid, else ""."""
        bad = {k: n for k, n in self.rejected_states.items() if n}
        if not bad:
            return ""
        what = {"size": "of another size", "header": "of another magic or version", "session": "of another session"}
        return " (ignored: " + ", ".join(f"{n} {what[k]}" for k, n in bad.items()) + ")"

    def _drain(self, sock: socket.socket) -> bool:
        """Receive every queued datagram; copy the valid state of highest ``seq`` into :attr:`rx`; whether one came.

        A few comparisons per datagram: its length, magic and version, nonce; the rest is counted and dropped.
        """
        buf, mv, size, best = self._in, self._in_mv, self.rx.size, -1
        while True:
            try:
                n = sock.recv_into(buf)
            except (BlockingIOError, InterruptedError):
                return best >= 0
            except ConnectionRefusedError:  # ICMP port unreachable: the plant is gone
                return best >= 0
            if n != size:
                if not buf.startswith(MAGIC_WELCOME):  # a welcome again (a hello repeated): not a state, no fault
                    self.rejected_states["size"] += 1
            elif not buf.startswith(self._head):
                self.rejected_states["header"] += 1
            elif mv[_NONCE_AT:_REJECTIONS_AT] != self._nonce_b:
                self.rejected_states["session"] += 1
            elif (seq := _U32.unpack_from(buf, _SEQ_AT)[0]) > best:
                best = seq
                self._mv[:] = mv[:size]

    def write(self, tau: np.ndarray) -> None:
        """Send tau (nv,) [N m] as the answer to the last state read (the next command number)."""
        tx = self.tx
        tx.tau[:] = tau
        self._number += 1
        tx.pack(0, self.state.seq, self._number, _now(), self._echo, self.nonce)
        with contextlib.suppress(ConnectionRefusedError, BlockingIOError):  # a dead plant: read() will say so
            self._sock.send(tx.buf)  # type: ignore[union-attr]

    def stop(self) -> None:
        """Send the stop flag (three times, each its own number: UDP may drop one; not without a session) and close
        the socket; never raises."""
        sock = self._sock
        if sock is None:
            return
        self.tx.tau[:] = 0.0
        for _ in range(3 if self.nonce else 0):  # no session (never welcomed): nothing to end
            self._number += 1
            with contextlib.suppress(OSError):
                sock.send(self.tx.pack(FLAG_STOP, self.state.seq, self._number, _now(), self._echo, self.nonce))
        with contextlib.suppress(OSError, KeyError, ValueError):
            self._poll.unregister(sock)
        sock.close()
        self._sock = None

    def stats(self) -> dict[str, int]:
        """The plant's counts from its newest state (late and lost commands, datagrams its fault injector dropped,
        the datagrams it rejected by kind: ``plant_rejected_<kind>``, :data:`REJECTION_KINDS`) and the states this
        robot ignored (``states_ignored_<kind>``: size, header, session)."""
        late, lost, dropped = map(int, self.plant_counts)
        out = {"plant_late_commands": late, "plant_lost_commands": lost, "plant_dropped": dropped}
        out.update({f"plant_rejected_{k}": int(n) for k, n in self.rx.rejected().items()})
        out.update({f"states_ignored_{k}": int(n) for k, n in self.rejected_states.items()})
        return out


__all__ = [
    "COMMAND",
    "FLAG_STOP",
    "HELLO",
    "REJECTIONS",
    "REJECTION_KINDS",
    "STATE",
    "VERSION",
    "WELCOME",
    "WELCOME_BUSY",
    "CommandCodec",
    "LoopbackRobot",
    "ProtocolError",
    "StateCodec",
    "check_host",
    "new_nonce",
    "parse_address",
]
