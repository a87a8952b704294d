"""nrftc.hw.plant_server: who can drive the plant (issue 30, "The plant obeys anyone"), each finding its own test.

The plant runs in a thread of this process (``PlantServer.serve``: what ``nrftc serve-plant`` runs); its client is a
:class:`~nrftc.hw.wire.LoopbackRobot`; forgers and floods are other processes (``python -c``, raw UDP sockets) or raw
sockets here. Datagrams are built from the module's own layouts or copied from the client's real ones (the
strongest forger: it even knows the nonce), so the tests say what the plant accepts, not how it parses.
The last test is the issue's "must show": ``nrftc hw run`` against ``nrftc serve-plant`` while another process
floods forged commands (slow: two runs of 2 s).
"""

from __future__ import annotations

import json
import os
import select
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from nrftc.experiment.config import load_experiment
from nrftc.hw.plant_server import PlantServer, session_counts
from nrftc.hw.wire import HELLO, MAGIC_HELLO, MAGIC_STATE, VERSION, LoopbackRobot
from nrftc.simulation.port import RobotSilent

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper_table2.yaml"
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
SIZES = (2, 2, 2)  # paper_table2: nq, nv, m

#: another process sending the datagram (hex) argv[1] to 127.0.0.1:argv[2] argv[3] times, argv[4] per millisecond;
#: with argv[5] == "bump" each copy's seq (offset 8) runs 1000 ahead of the plant's clock (1 ms ticks from the
#: template's) and its number (offset 12) counts up: the newest command of every tick, to a plant that obeys anyone;
#: it prints how many it sent
SENDER = r"""
import socket, struct, sys, time
data, port, count, per_ms = bytearray.fromhex(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
bump = sys.argv[5] == "bump"
seq0, num0 = struct.unpack_from("<II", data, 8)
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
t0 = time.monotonic()
for i in range(count):
    if bump:
        struct.pack_into("<II", data, 8, seq0 + 1000 + int((time.monotonic() - t0) * 1e3), num0 + 1000 + i)
    s.sendto(data, ("127.0.0.1", port))
    if i % per_ms == per_ms - 1:
        time.sleep(max(0.0, t0 + (i + 1) / per_ms * 1e-3 - time.monotonic()))
print(count, flush=True)
"""


@pytest.fixture(scope="module")
def exp():
    return load_experiment(CONFIG)


class Plant:
    """A :class:`PlantServer` serving in a thread; :attr:`error` keeps what killed it (None: nothing)."""

    def __init__(self, exp, sessions=1):
        self.server = PlantServer(exp)
        self.port = self.server.port
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._serve, args=(sessions,), daemon=True)
        self.thread.start()

    def _serve(self, sessions):
        try:
            self.server.serve(sessions, idle_timeout=10.0)
        except BaseException as err:  # the finding: a flood of hellos killed it (RecursionError)
            self.error = err

    def robot(self, **kw) -> LoopbackRobot:
        kw = {"timeout": 0.5, "connect_timeout": 5.0, **kw}
        return LoopbackRobot(("127.0.0.1", self.port), *SIZES, 1e-3, **kw)

    def close(self):
        self.thread.join(15.0)
        self.server.close()


@pytest.fixture
def plant(exp):
    p = Plant(exp)
    yield p
    p.close()


class Tap:
    """A socket stand-in for :attr:`LoopbackRobot._sock`: records what the robot sends, ``mutate`` may change it."""

    def __init__(self, sock):
        self.sock, self.sent, self.mutate = sock, [], None

    def send(self, data):
        data = bytearray(data)
        if self.mutate is not None:
            self.mutate(data)
        self.sent.append(bytes(data))
        return self.sock.send(data)

    def __getattr__(self, name):
        return getattr(self.sock, name)


def cycles(robot, n, tau):
    """n cycles of ``write(tau)`` then ``read()``; the torques the plant reports it applied (n, nv)."""
    out = []
    for _ in range(n):
        robot.write(tau)
        out.append(np.array(robot.read().tau_measured))
    return np.array(out)


def sender(data: bytes, port: int, count: int, per_ms: int, bump: bool = False) -> subprocess.Popen:
    """:data:`SENDER` in another process."""
    args = [sys.executable, "-c", SENDER, data.hex(), str(port), str(count), str(per_ms), "bump" if bump else "-"]
    return subprocess.Popen(args, stdout=subprocess.PIPE, text=True)


def sent_by(p: subprocess.Popen) -> int:
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 0
    return int(out)


def test_forged_commands_from_another_process_are_dropped_and_counted(plant, capsys):
    """Another process sends copies of the client's own command (its nonce too) with 50 N m: none is applied."""
    robot = plant.robot()
    robot.connect()
    good = np.array([0.5, -0.5])
    cycles(robot, 20, good)
    robot.tx.tau[:] = [50.0, -50.0]  # the client's last datagram, header and nonce as they are, another torque
    forger = sender(bytes(robot.tx.buf), plant.port, 1000, 2, bump=True)
    applied = []
    while forger.poll() is None:
        applied.append(cycles(robot, 10, good))
    sent = sent_by(forger)
    applied.append(cycles(robot, 20, good))
    stats = robot.stats()
    robot.stop()
    plant.close()
    applied = np.concatenate(applied)
    assert len(applied) > 300
    np.testing.assert_array_equal(applied, np.tile(good, (len(applied), 1)))  # the client's torque, every tick
    assert 0.95 * sent <= stats["plant_rejected_foreign"] <= sent == 1000
    assert plant.server.counts["foreign"] == stats["plant_rejected_foreign"]
    log = [line for line in capsys.readouterr().err.splitlines() if "rejected a command from another sender" in line]
    assert len(log) == 3 and "every one is counted" in log[-1]  # logged, bounded
    assert f"{stats['plant_rejected_foreign']} commands from other senders" in session_counts(plant.server.counts)


def test_a_second_hello_does_not_take_over_a_live_session(exp):
    """Another client's hello during a live session is refused (a busy welcome, nothing streamed to it); the
    session goes on; once it ends, the other client is served."""
    plant = Plant(exp, sessions=2)
    robot = plant.robot()
    robot.connect()
    first = robot.state.seq
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.bind(("127.0.0.1", 0))
    other.settimeout(0.05)
    hello = HELLO.pack(MAGIC_HELLO, VERSION, 0, *SIZES)
    got: list[bytes] = []
    seqs = []
    for k in range(300):
        if k % 30 == 0:
            other.sendto(hello, ("127.0.0.1", plant.port))
        robot.write([0.0, 0.0])
        seqs.append(robot.read().seq)
        with_data = select.select([other], [], [], 0)[0]
        if with_data:
            got.append(other.recv(4096))
    assert not [d for d in got if d[:4] == MAGIC_STATE]  # nothing of the session goes to the other client
    assert got and all(d[:4] == b"NRFW" and d[6] & 1 for d in got)  # WELCOME_BUSY
    assert seqs[0] > first and np.all(np.diff(seqs) >= 1)  # the session was never restarted
    assert plant.server.counts["refused_hellos"] == 10
    nonce = robot.nonce
    robot.stop()
    other.close()
    try:
        second = plant.robot()  # the session ended: the next client is served, with a nonce of its own
        assert second.connect().seq == 0 and second.nonce not in (0, nonce)
        second.stop()
    finally:
        plant.close()
    assert plant.error is None and plant.server.sessions == 2


def test_a_client_of_a_busy_plant_says_so(plant):
    """A second LoopbackRobot while a session is live: busy welcomes until its connect timeout, then one line."""
    robot = plant.robot()
    robot.connect()
    late = plant.robot(connect_timeout=0.3)
    with pytest.raises(RobotSilent, match=r"is busy with another session .*takes a new session once that one ends"):
        late.connect()
    late.stop()
    cycles(robot, 5, [0.0, 0.0])
    robot.stop()
    assert 2 <= plant.server.counts["refused_hellos"] <= 4  # one hello every 0.1 s
    assert plant.server.counts["foreign"] == 0  # the busy client's stop() sent nothing: it had no session


def test_a_flood_of_hellos_does_not_kill_serve_plant(plant):
    """8,000 fitting hellos from another process over 4 s during a session (a plant that handles a hello by calling
    itself dies of RecursionError after about 1,000): refused and counted; the plant lives, the session runs on."""
    robot = plant.robot()
    robot.connect()
    flood = sender(HELLO.pack(MAGIC_HELLO, VERSION, 0, *SIZES), plant.port, 8000, 2)
    seqs = []
    try:
        while flood.poll() is None:
            robot.write([0.0, 0.0])
            seqs.append(robot.read().seq)
    except RobotSilent:  # the session was taken from it: the test fails below, once the flood is over
        pass
    sent = sent_by(flood)
    time.sleep(0.5)
    assert plant.error is None and plant.thread.is_alive()
    cycles(robot, 20, [0.0, 0.0])
    robot.stop()
    plant.close()
    assert plant.error is None and not plant.thread.is_alive()  # it ended with the session's stop, not an error
    assert len(seqs) > 2000 and np.all(np.diff(seqs) >= 1)
    assert 0.95 * sent <= plant.server.counts["refused_hellos"] <= sent == 8000


def test_nan_inf_wrong_version_replayed_and_future_commands_are_rejected_and_counted(plant, capsys):
    """From the session's own socket: each bad command answers one state alone; the plant holds the last good
    torque (the next states report it) and counts each by kind."""
    robot = plant.robot()
    robot.connect()
    tap = robot._sock = Tap(robot._sock)
    old, good = np.array([0.3, 0.3]), np.array([0.5, -0.5])
    cycles(robot, 5, old)
    replay = tap.sent[-1]  # a command the plant accepted (0.3 N m)
    cycles(robot, 20, good)

    def version(d):
        d[4:6] = (VERSION + 7).to_bytes(2, "little")

    def future(d):
        d[8:12] = (int.from_bytes(d[8:12], "little") + 1000).to_bytes(4, "little")

    def reorder(d):  # an older state's seq, a fresh number: answers a state older than the last accepted one
        d[8:12] = (int.from_bytes(d[8:12], "little") - 10).to_bytes(4, "little")

    cases = [("nan", [np.nan, 1.0], None), ("inf", [2.0, np.inf], None), ("version", [3.0, 3.0], version),
             ("future", [4.0, 4.0], future), ("reorder", [6.0, 6.0], reorder), ("replay", None, None)]  # fmt: skip
    for name, tau, mutate in cases:
        if tau is None:
            robot._sock.sock.send(replay)  # the accepted command of before, byte for byte
        else:
            tap.mutate = mutate
            robot.write(np.array(tau))
            tap.mutate = None
        held = [np.array(robot.read().tau_measured) for _ in range(3)]  # no answer: the plant holds
        np.testing.assert_array_equal(held, np.tile(good, (3, 1)), err_msg=name)
        cycles(robot, 10, good)
    stats = robot.stats()
    robot.stop()
    plant.close()
    rejected = {k: stats[f"plant_rejected_{k}"] for k in ("non_finite", "wrong_version", "future", "replayed")}
    assert rejected == {"non_finite": 2, "wrong_version": 1, "future": 1, "replayed": 2}
    assert stats["plant_rejected_foreign"] == stats["plant_rejected_wrong_nonce"] == 0
    err = capsys.readouterr().err
    assert err.count("rejected a command with a non-finite torque") == 2
    assert "rejected a replayed or reordered command" in err and "rejected a command for a state not sent" in err


def test_a_command_without_the_session_nonce_is_rejected(plant):
    """The session's own sender, a wrong nonce (what a spoofer of its address would send): rejected, counted."""
    robot = plant.robot()
    robot.connect()
    tap = robot._sock = Tap(robot._sock)
    good = np.array([0.5, -0.5])
    cycles(robot, 10, good)

    def wrong_nonce(d):
        d[32:40] = (int.from_bytes(d[32:40], "little") ^ 1).to_bytes(8, "little")

    tap.mutate = wrong_nonce
    robot.write([9.0, 9.0])
    tap.mutate = None
    np.testing.assert_array_equal([robot.read().tau_measured for _ in range(3)], np.tile(good, (3, 1)))
    cycles(robot, 5, good)
    assert robot.stats()["plant_rejected_wrong_nonce"] == 1
    robot.stop()


def test_a_hello_from_the_session_itself_gets_its_welcome_again_and_restarts_nothing(plant):
    robot = plant.robot()
    robot.connect()
    cycles(robot, 10, [0.0, 0.0])
    seq = robot.state.seq
    robot._sock.send(HELLO.pack(MAGIC_HELLO, VERSION, 0, *SIZES))  # as if its welcome was lost
    seqs = [robot.read().seq for _ in range(5)]  # the welcome is not a state: ignored by read
    assert seqs[0] > seq and np.all(np.diff(seqs) >= 1) and plant.server.counts["refused_hellos"] == 0
    assert robot.stats()["states_ignored_size"] == 0
    robot.stop()


# ----------------------------------------------------------------------------------------------- --host
def serve_plant(*args: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "nrftc", "serve-plant", str(CONFIG), "--port", "0", *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


def test_host_0000_needs_allow_remote(exp):
    """``--host 0.0.0.0`` alone: one line naming --allow-remote, exit 2, nothing bound. With it: a warning that the
    protocol is not authenticated, then it listens."""
    p = serve_plant("--host", "0.0.0.0")
    try:
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 2 and out == "", err
    assert err.count("\n") == 1 and err.startswith("nrftc: error: --host '0.0.0.0': 0.0.0.0 is not a loopback")
    assert "--allow-remote" in err
    with pytest.raises(ValueError, match="not a loopback address"):
        PlantServer(exp, host="0.0.0.0")
    p = serve_plant("--host", "0.0.0.0", "--allow-remote")
    try:
        line = p.stdout.readline()
        assert line.startswith("nrftc serve-plant: listening on 0.0.0.0:"), line
    finally:
        p.terminate()
        out, err = p.communicate(timeout=30)
    assert "not a loopback address (--allow-remote): the protocol is not authenticated" in err
    assert p.returncode == 0


# ----------------------------------------------------------------------------------------------- the must-show
#: another process flooding 127.0.0.1:argv[1] until SIGTERM, then printing how many datagrams it sent: per
#: millisecond 25 commands in the documented layout (a guessed nonce, 50 N m on each joint, seq running ahead of the
#: plant's clock, numbers counting up) and 25 datagrams of garbage behind a command's magic
FORGER = r"""
import os, secrets, signal, socket, struct, sys, time
port = int(sys.argv[1])
signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
head = struct.Struct("<4sHHIIqqQ")
tau = struct.pack("<2d", 50.0, -50.0)
sent, t0 = 0, time.monotonic()
try:
    while True:
        seq = int((time.monotonic() - t0) * 1e3) + 5
        for _ in range(25):
            s.sendto(head.pack(b"NRFC", 2, 0, seq, 10**6 + sent, 0, 0, secrets.randbits(64)) + tau, ("127.0.0.1", port))
            s.sendto(b"NRFC" + os.urandom(44), ("127.0.0.1", port))
            sent += 2
        time.sleep(0.001)
finally:
    print(sent, flush=True)
"""


def hw_run_metrics(port: int, out: Path) -> dict:
    cmd = [sys.executable, "-m", "nrftc", "hw", "run", str(CONFIG), "--controller", "NRFTC", "--duration", "2",
           "--set", "output.transient=1.0", "--connect", f"127.0.0.1:{port}", "--out", str(out), "--no-html",
           "--no-figures", "--no-compare-sim", "--quiet"]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    return json.loads((out / "metrics.json").read_text())["NRFTC"]


@pytest.mark.slow
def test_a_flood_of_forged_commands_does_not_change_the_tracking(tmp_path):
    """``nrftc hw run`` against ``nrftc serve-plant``, undisturbed, then while another process floods the plant's port
    with forged commands (a command's layout, a guessed nonce, 50 N m; and garbage behind the magic): the tracking
    error within 10 % of the undisturbed run's, the forged datagrams counted in the run's ``loop`` section (the
    forger's own count covers its whole life, also before and after the session) and in the plant's last line."""
    plant = serve_plant("--realtime", "--sessions", "2")
    try:
        port = int(plant.stdout.readline().strip().rpartition(":")[2])
        calm = hw_run_metrics(port, tmp_path / "calm")
        forger = subprocess.Popen([sys.executable, "-c", FORGER, str(port)], stdout=subprocess.PIPE, text=True)
        try:
            time.sleep(0.3)
            flooded = hw_run_metrics(port, tmp_path / "flood")
        finally:
            forger.terminate()
        sent = sent_by(forger)
        _, err = plant.communicate(timeout=60)
    finally:
        plant.kill()
    loop = flooded["loop"]
    forged = loop["plant_rejected_foreign"] + loop["plant_rejected_bad"]
    print(f"\nNRFTC rms_after [m] calm {calm['rms_after']}, flooded {flooded['rms_after']}")
    print(f"NRFTC max_abs_after [m] calm {calm['max_abs_after']}, flooded {flooded['max_abs_after']}")
    print(f"forged datagrams sent {sent} (the forger's whole life), counted in the run's loop section {forged} "
          f"({loop['plant_rejected_foreign']} foreign, {loop['plant_rejected_bad']} bad)")  # fmt: skip
    print(f"missed deadlines calm {calm['loop']['missed_deadlines']}, flooded {loop['missed_deadlines']}")
    # the tracking error: max |e| after the first second, the run's (the largest axis) within 10 %, and each axis
    # within 10 % or a micron. The RMS is printed too; it moves with missed deadlines (at a load of 7 on this
    # 2-core VM, with 21 in the undisturbed run, the two differed by 20 % in y). Below a micron one late command
    # (the flooding process takes CPU from the plant and the loop on 2 cores) moves an axis's max |e| by 10-20 %:
    # measured on a quiet machine over 6 runs, y calm 5.7e-7 to 6.7e-7 m (undisturbed runs differ as much), y
    # flooded 6.1e-7 to 7.8e-7 m, x 6.83e-4 m both ways within 1 %. A forged command applied even once moves the
    # error by millimetres (0.137 m before the session nonce).
    assert max(flooded["max_abs_after"]) == pytest.approx(max(calm["max_abs_after"]), rel=0.10)
    np.testing.assert_allclose(flooded["max_abs_after"], calm["max_abs_after"], rtol=0.10, atol=1e-6)
    assert calm["loop"]["plant_rejected_foreign"] == 0
    assert loop["plant_rejected_foreign"] > 10_000 and loop["plant_rejected_bad"] > 10_000
    assert "commands from other senders" in err  # the plant's last-session line
