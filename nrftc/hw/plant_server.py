r"""``nrftc serve-plant``: the experiment's plant as a separate process, paced at the wall clock, on UDP.

The plant behaves like a real arm's controller box. It owns the clock: every ``control_dt`` it takes the
command that answered its previous state (or holds the last torque when that command is late or lost),
moves the physics one control period (the backend the config's ``plant.engine`` names, with the
realistic-plant effects: sensing, actuation chain, friction, payload, pushes), and sends the new state.
With no accepted command for ``watchdog`` (default 50 ms) it applies zero torque plus damping ``-d v`` and says so in
the state's status. The protocol is :mod:`nrftc.hw.wire`'s (``docs/hardware.md``): one session at a time,
driven only by the hello's sender with the session's nonce; every other datagram is rejected, counted by kind
(the last-session line, the states' counts) and logged (the first :data:`LOG_FIRST` of each kind per session).

The fault injector drops each datagram (both ways) with probability ``drop`` and delays the states it sends
by ``delay_ms``; it is seeded (``seed``), so a faulty run repeats.
"""

from __future__ import annotations

import collections
import contextlib
import gc
import math
import select
import socket
import sys
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..simulation.port import STATUS_OK, STATUS_STOPPED, STATUS_WATCHDOG
from .timing import Pacer, set_realtime
from .wire import (
    COMMAND,
    FLAG_STOP,
    HELLO,
    MAGIC_COMMAND,
    MAGIC_HELLO,
    MAGIC_WELCOME,
    REJECTION_KINDS,
    VERSION,
    WELCOME,
    WELCOME_BUSY,
    StateCodec,
    check_host,
    new_nonce,
)

if TYPE_CHECKING:
    from ..experiment.scenario import Experiment

_now = time.monotonic_ns


@dataclass(frozen=True)
class FaultSettings:
    """The plant's fault injector and watchdog.

    Attributes:
        drop: probability [-] in [0, 1) that a datagram (state out, command in) is dropped.
        delay_ms: delay [ms] >= 0 of every state sent.
        seed: the injector's seed.
        watchdog: time [s] without an accepted command after which the plant applies zero torque plus damping.
        damping: the watchdog's damping d [N m s/rad].
        idle: time [s] without an accepted command after which the session ends (the plant waits for a new hello).
    """

    drop: float = 0.0
    delay_ms: float = 0.0
    seed: int = 0
    watchdog: float = 0.05
    damping: float = 5.0
    idle: float = 2.0

    def __post_init__(self) -> None:
        if not (0.0 <= self.drop < 1.0):
            raise ValueError(f"--drop {self.drop!r}: expected a probability in [0, 1)")
        if not (self.delay_ms >= 0 and math.isfinite(self.delay_ms)):
            raise ValueError(f"--delay-ms {self.delay_ms!r}: expected a finite number >= 0 [ms]")
        if not (self.watchdog > 0 and self.damping >= 0 and self.idle > self.watchdog):
            raise ValueError(
                f"--watchdog-ms {self.watchdog * 1e3!r}, damping {self.damping!r}, idle {self.idle!r} s: expected a "
                "watchdog > 0, a damping >= 0 and an idle time longer than the watchdog"
            )


class PlantServer:
    """One experiment's plant served on UDP, one session at a time (see the module docstring).

    Args:
        exp: the :class:`~nrftc.experiment.scenario.Experiment` (its plant, start state, ``sim`` settings).
        host, port: where to listen (port 0: any free port; :attr:`port` then says which); a loopback address
            unless ``allow_remote``.
        faults: :class:`FaultSettings`.
        allow_remote: let ``host`` be a non-loopback address (the protocol is not authenticated).

    Attributes:
        sessions: sessions started; counts: the current (or last) session's counts (``ticks``, ``on_time``,
            ``late``, ``dropped``, ``watchdog_ticks`` and one per :data:`~nrftc.hw.wire.REJECTION_KINDS`).
        peer, nonce: the live session's sender (host, port) and nonce (None, 0 between sessions).

    Raises:
        ValueError: ``host`` unknown, or not a loopback address without ``allow_remote``.
        OSError: the address cannot be bound.
    """

    def __init__(self, exp: Experiment, host: str = "127.0.0.1", port: int = 0, faults: FaultSettings | None = None,
                 allow_remote: bool = False):  # fmt: skip
        self.exp = exp
        self.faults = faults or FaultSettings()
        addr = check_host(host, allow_remote)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((addr, port))
        self.sock.setblocking(False)
        self.host, self.port = self.sock.getsockname()[:2]
        self.poll = select.poll()
        self.poll.register(self.sock, select.POLLIN)
        rb = exp.robot
        self.nq, self.nv, self.m = exp.plant_model.nq, exp.plant_model.nv, rb.task.m
        self.period = exp.sim.control_dt
        self.tx = StateCodec(self.nq, self.nv, self.m)
        self.cmd_size = COMMAND.size + 8 * self.nv
        self.rx = bytearray(max(self.cmd_size, WELCOME.size) + 64)  # longer datagrams show as longer, not cut
        self.rx_tau = np.frombuffer(self.rx, "<f8", self.nv, COMMAND.size)
        self._finite = np.zeros(self.nv, dtype=bool)
        self.rng = np.random.default_rng(self.faults.seed)
        self.sessions = 0
        self.counts: dict[str, int] = {}
        self.peer: Any = None
        self.nonce = 0
        self._number = 0  # the newest accepted command's number and seq
        self._cseq = 0

    def serve(self, sessions: int | None = None, idle_timeout: float | None = None) -> None:
        """Answer hellos and run their sessions, one after the other; return after ``sessions`` of them (None: run
        until stopped) or ``idle_timeout`` [s] without a hello."""
        while sessions is None or self.sessions < sessions:
            peer = self._wait_hello(idle_timeout)
            if peer is None:
                return
            self.sessions += 1
            was = gc.isenabled()
            gc.collect()
            gc.disable()
            try:
                self._session(peer)
            finally:
                self.peer, self.nonce = None, 0
                if was:
                    gc.enable()

    def _wait_hello(self, idle_timeout: float | None) -> Any:
        """The sender of the first hello that fits (its welcome sent with a new nonce), or None after the timeout."""
        end = math.inf if idle_timeout is None else time.monotonic() + idle_timeout
        while time.monotonic() < end:
            if not self.poll.poll(200):
                continue
            with contextlib.suppress(BlockingIOError, ConnectionRefusedError):
                n, peer = self.sock.recvfrom_into(self.rx)
                if n == HELLO.size and self.rx[:4] == MAGIC_HELLO:
                    _, version, _, nq, nv, m = HELLO.unpack_from(self.rx)
                    if version != VERSION:  # the 20 bytes every version's welcome starts with: the client can
                        # name both versions (version 1's reads them as its whole welcome)
                        self._send(HELLO.pack(MAGIC_WELCOME, VERSION, 0, self.nq, self.nv, self.m), peer)
                    elif (nq, nv, m) != (self.nq, self.nv, self.m):  # the plant's sizes; no session
                        self._send(WELCOME.pack(MAGIC_WELCOME, VERSION, 0, self.nq, self.nv, self.m, 0), peer)
                    else:
                        self.nonce = new_nonce()
                        self._welcome(peer)
                        return peer
        return None

    def _welcome(self, peer: Any, busy: bool = False) -> None:
        """The session's welcome (its nonce) to ``peer``, or the busy one (nonce 0)."""
        flags, nonce = (WELCOME_BUSY, 0) if busy else (0, self.nonce)
        self._send(WELCOME.pack(MAGIC_WELCOME, VERSION, flags, self.nq, self.nv, self.m, nonce), peer)

    def _send(self, data: bytes | bytearray, peer: Any) -> None:
        """sendto, never raising (a gone peer is noticed by the idle time)."""
        with contextlib.suppress(OSError):
            self.sock.sendto(data, peer)

    def _session(self, peer: Any) -> None:
        """Reset the plant, then tick until a stop command or ``idle`` without an accepted command."""
        exp, f = self.exp, self.faults
        plant = exp.make_plant()
        backend = exp.make_backend(plant)  # the engine the config's plant.engine names (Pinocchio by default)
        backend.reset(exp.q0, exp.v0, 0.0)
        from ..simulation.plant.path import SignalPath

        path = SignalPath(plant.sensing, plant.actuation, exp.sim.torque_limits)  # what simulate() puts around it
        path.reset(exp.q0, exp.v0, self.period)
        sub, dt = exp.sim.substeps, exp.sim.dt
        tau_cmd, tau = np.zeros(self.nv), np.zeros(self.nv)
        c = {"ticks": 0, "on_time": 0, "late": 0, "dropped": 0, "watchdog_ticks": 0}
        c.update(dict.fromkeys(REJECTION_KINDS, 0))
        self.counts, self.peer, self._number, self._cseq = c, peer, 0, 0
        delayed: collections.deque = collections.deque()
        delay_ns = round(f.delay_ms * 1e6)
        watchdog_ns, last_cmd = round(f.watchdog * 1e9), _now()
        idle_ns = round(f.idle * 1e9)
        status, seq, diverged = STATUS_OK, 0, False
        pacer = Pacer(self.period, spin=100e-6)
        pacer.start()
        while True:
            if seq > 0:
                got, stop = self._commands(seq, tau_cmd, c)
                if stop:
                    return
                now = _now()
                if got:
                    last_cmd = now
                elif now - last_cmd > idle_ns:  # the client is gone: back to waiting for a hello
                    c["abandoned"] = 1
                    return
                status = STATUS_OK
                if now - last_cmd > watchdog_ns:  # no command for too long: zero torque plus damping
                    np.multiply(backend.state()[1], -f.damping, out=tau)
                    status = STATUS_WATCHDOG
                    c["watchdog_ticks"] += 1
                else:
                    tau[:] = path.command(tau_cmd)[0]  # actuation chain (delay, clamp, lag) or the bare clamp
                if not diverged:
                    backend.apply(tau)
                    t0 = (seq - 1) * self.period  # the control grid's times, as simulate() gives them
                    for j in range(sub):
                        vv = backend.advance(dt, t0 + j * dt)
                    diverged = not (vv <= exp.sim.v_max**2)
                if diverged:
                    status = STATUS_STOPPED
            self._send_state(plant, backend, path, tau, status, seq, peer, delayed, delay_ns, c)
            c["ticks"] = seq = seq + 1
            pacer.wait()

    def _commands(self, seq: int, tau_cmd: np.ndarray, c: dict[str, int]) -> tuple[bool, bool]:
        """Drain the socket (at most :data:`MAX_DRAIN` datagrams per tick): the newest accepted command into
        tau_cmd (nv,) [N m]; (an accepted command came, an accepted stop came). Every other datagram is rejected by
        kind (:meth:`_reject`); hellos during the session are answered (the same welcome to its sender, the busy
        one, once per tick, to anyone else)."""
        got = stop = busy_sent = False
        rx, sock, size, peer0, nonce = self.rx, self.sock, self.cmd_size, self.peer, self.nonce
        for _ in range(MAX_DRAIN):
            try:
                n, peer = sock.recvfrom_into(rx)
            except (BlockingIOError, ConnectionRefusedError, InterruptedError):
                break
            if n == HELLO.size and rx[:4] == MAGIC_HELLO:
                if peer == peer0:
                    self._welcome(peer)  # its welcome was lost: the same one again (no restart)
                else:
                    self._reject("refused_hellos", peer, c)
                    if not busy_sent:
                        busy_sent = True
                        self._welcome(peer, busy=True)
                continue
            if n != size or rx[:4] != MAGIC_COMMAND:
                self._reject("bad", peer, c)
                continue
            if peer != peer0:
                self._reject("foreign", peer, c)
                continue
            if self.faults.drop and self.rng.random() < self.faults.drop:
                c["dropped"] += 1
                continue
            _, version, flags, cseq, number, _, _, cnonce = COMMAND.unpack_from(rx)
            if version != VERSION:
                self._reject("wrong_version", peer, c)
            elif cnonce != nonce:
                self._reject("wrong_nonce", peer, c)
            elif number <= self._number:
                self._reject("replayed", peer, c)
            elif flags & FLAG_STOP:
                self._number, stop = number, True
            elif cseq >= seq:
                self._reject("future", peer, c)
            elif cseq < self._cseq:
                self._reject("replayed", peer, c)
            elif not np.isfinite(self.rx_tau, out=self._finite).all():
                self._reject("non_finite", peer, c)
            else:  # accepted: the newest wins (a late one still beats an older held torque)
                self._number, self._cseq = number, cseq
                if cseq == seq - 1:
                    c["on_time"] += 1
                else:
                    c["late"] += 1
                tau_cmd[:] = self.rx_tau
                got = True
        return got, stop

    def _reject(self, kind: str, peer: Any, c: dict[str, int]) -> None:
        """Count a rejected datagram; log the first :data:`LOG_FIRST` of each kind per session on stderr."""
        k = c[kind] = c[kind] + 1
        if k <= LOG_FIRST:
            what = _REJECTED[kind].format(session=_addr(self.peer))
            more = f" (the first {LOG_FIRST} of each kind are logged, every one is counted)" if k == LOG_FIRST else ""
            print(f"nrftc serve-plant: rejected {what} from {_addr(peer)}{more}", file=sys.stderr, flush=True)

    def _send_state(self, plant, backend, path, tau, status, seq, peer, delayed, delay_ns, c) -> None:
        """Fill and send (or drop, or queue for the delay) the state of tick ``seq``; flush due delayed states."""
        tx = self.tx
        q, v = backend.state()
        t = seq * self.period
        q, v, fh = path.measure(q, v, plant.force(t, q, v))  # the sensing chain: what the encoders report
        tx.q[:], tx.v[:], tx.tau[:] = q, v, tau
        tx.f[:] = 0.0 if fh is None else fh
        lost = max(0, seq - 1 - c["on_time"] - c["late"]) if seq else 0
        now = _now()
        tx.pack(status, seq, c["late"], lost, c["dropped"], now, t, self.nonce, tuple(c[k] for k in REJECTION_KINDS))
        if self.faults.drop and self.rng.random() < self.faults.drop:
            c["dropped"] += 1
        elif delay_ns:
            delayed.append((now + delay_ns, bytes(tx.buf)))
        else:
            self._send(tx.buf, peer)
        while delayed and delayed[0][0] <= now:
            self._send(delayed.popleft()[1], peer)

    def close(self) -> None:
        """Close the socket."""
        with contextlib.suppress(OSError):
            self.sock.close()


def _addr(peer: Any) -> str:
    return "nobody" if peer is None else f"{peer[0]}:{peer[1]}"


#: the most datagrams a tick drains (a flood faster than that waits in the socket, or is dropped by the kernel,
#: while the plant keeps its clock)
MAX_DRAIN = 512
#: rejected datagrams logged per kind and session (every one is counted)
LOG_FIRST = 3
#: what each rejection kind is, in the log line (``{session}``: the session's sender)
_REJECTED = {
    "bad": "a datagram of another size or magic",
    "foreign": "a command from another sender than the session's ({session})",
    "refused_hellos": "a hello during the session of {session}",
    "wrong_version": "a command of another protocol version",
    "wrong_nonce": "a command without the session's nonce",
    "replayed": "a replayed or reordered command (its number or seq not above the last accepted one's)",
    "future": "a command for a state not sent yet",
    "non_finite": "a command with a non-finite torque (the last good torque is held)",
}

#: the words of a session's counts, in the order the last-session line gives them
_COUNT_WORDS = {
    "ticks": "ticks",
    "on_time": "on time",
    "late": "late",
    "dropped": "dropped",
    "watchdog_ticks": "watchdog ticks",
    "bad": "bad datagrams",
}
#: the rejections after them (``bad`` is among the counts above)
_REJECTED_WORDS = {
    "foreign": "commands from other senders",
    "refused_hellos": "hellos refused",
    "wrong_version": "of another version",
    "wrong_nonce": "without the session's nonce",
    "replayed": "replayed or reordered",
    "future": "for future states",
    "non_finite": "non-finite",
}


def session_counts(counts: dict[str, int]) -> str:
    """``5102 ticks, 5090 on time, 12 late, 0 dropped, 0 watchdog ticks, 0 bad datagrams; rejected: none``: a
    session's counts (the rejections, when ``counts`` has them: the kinds with a count, or none)."""
    text = ", ".join(f"{counts[k]} {w}" for k, w in _COUNT_WORDS.items() if k in counts)
    if any(k in counts for k in _REJECTED_WORDS):
        rejected = [f"{counts[k]} {w}" for k, w in _REJECTED_WORDS.items() if counts.get(k)]
        text += "; rejected: " + (", ".join(rejected) or "none")
    return text


def serve_plant(exp: Experiment, host: str, port: int, faults: FaultSettings, realtime: bool = False,
                sessions: int | None = None, allow_remote: bool = False) -> int:  # fmt: skip
    """Serve ``exp``'s plant until stopped (SIGINT/SIGTERM) or after ``sessions``; print the address first.

    The first line on stdout is ``nrftc serve-plant: listening on HOST:PORT`` (a parent that passed port 0
    reads the port from it); the last, on stderr, the counts of the last session. SIGINT and SIGTERM stop it
    (exit 0). A non-loopback ``host`` needs ``allow_remote``, and a warning on stderr says the protocol is not
    authenticated.

    Raises:
        ValueError: a non-loopback ``host`` without ``allow_remote``, or an unknown one.
        OSError: the address cannot be bound.
    """
    server = PlantServer(exp, host, port, faults, allow_remote)
    if not server.host.startswith("127."):
        print(f"nrftc serve-plant: warning: listening on {server.host}, not a loopback address (--allow-remote): "
              "the protocol is not authenticated; anyone on the network who can read its datagrams can drive the "
              "plant", file=sys.stderr, flush=True)  # fmt: skip
    if realtime:
        print(f"nrftc serve-plant: {set_realtime()}", file=sys.stderr, flush=True)
    from ..core.exceptions import Terminated

    try:  # a stop signal right after the address line (a parent that read it stops us at once) is a stop too
        print(f"nrftc serve-plant: listening on {server.host}:{server.port}", flush=True)
        server.serve(sessions)
    except (KeyboardInterrupt, Terminated) as err:  # the way to stop a server: not an error
        print(f"nrftc serve-plant: stopped ({getattr(err, 'name', 'SIGINT')})", file=sys.stderr, flush=True)
    finally:
        server.close()
        if server.counts:
            print(f"nrftc serve-plant: last session: {session_counts(server.counts)}", file=sys.stderr, flush=True)
    return 0


__all__ = ["FaultSettings", "PlantServer", "serve_plant", "session_counts"]
