"""nrftc.hw.wire: the datagram layouts, the address check and LoopbackRobot against a scripted plant socket."""

from __future__ import annotations

import select
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from nrftc.hw.wire import (
    COMMAND,
    HELLO,
    MAGIC_WELCOME,
    REJECTION_KINDS,
    REJECTIONS,
    STATE,
    VERSION,
    WELCOME,
    CommandCodec,
    LoopbackRobot,
    ProtocolError,
    StateCodec,
    parse_address,
)
from nrftc.simulation.port import RobotSilent


def test_layout_sizes_are_the_documented_ones():
    assert (HELLO.size, WELCOME.size, STATE.size + REJECTIONS.size, COMMAND.size) == (20, 28, 80, 40)  # docs' table
    assert len(REJECTION_KINDS) == 8 and VERSION == 2
    assert StateCodec(7, 7, 6).size == 80 + 8 * (7 + 14 + 6)
    assert CommandCodec(7).size == 40 + 56


def test_state_round_trip_and_bad_datagrams():
    tx, rx = StateCodec(2, 2, 2), StateCodec(2, 2, 2)
    tx.q[:], tx.v[:], tx.tau[:], tx.f[:] = [1, 2], [3, 4], [5, 6], [7, 8]
    rx.buf[:] = tx.pack(1, 42, 3, 4, 5, 123456789, 0.042, 2**63 + 5, tuple(range(8)))
    assert rx.header(rx.size)[2:] == (1, 42, 3, 4, 5, 123456789, 0.042, 2**63 + 5)
    assert rx.rejected() == dict(zip(REJECTION_KINDS, range(8)))
    np.testing.assert_array_equal(np.concatenate([rx.q, rx.v, rx.tau, rx.f]), np.arange(1.0, 9.0))
    with pytest.raises(ProtocolError, match="bytes"):
        rx.header(rx.size - 8)
    rx.buf[:4] = b"XXXX"
    with pytest.raises(ProtocolError, match="magic"):
        rx.header(rx.size)


@pytest.mark.parametrize(
    ("text", "msg"),
    [("127.0.0.1", "HOST:PORT"), ("127.0.0.1:0", "HOST:PORT"), ("127.0.0.1:70000", "HOST:PORT"),
     ("8.8.8.8:5000", "not a loopback address")],
)  # fmt: skip
def test_parse_address_refuses_bad_and_remote_addresses(text, msg):
    with pytest.raises(ValueError, match=msg):
        parse_address(text)


def test_parse_address_loopback_and_remote_when_allowed():
    assert parse_address("localhost:5000") == ("127.0.0.1", 5000)
    assert parse_address("10.0.0.2:5000", allow_remote=True) == ("10.0.0.2", 5000)


NONCE = 0x1234_5678_9ABC_DEF0


class ScriptedPlant(threading.Thread):
    """Answers one hello with a welcome of the given sizes, then sends ``states`` states and records commands."""

    def __init__(self, sizes=(2, 2, 2), states=3):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(5.0)
        self.port = self.sock.getsockname()[1]
        self.sizes, self.states = sizes, states
        self.commands: list[tuple] = []

    def run(self):
        try:
            _, peer = self.sock.recvfrom(64)
            self.sock.sendto(WELCOME.pack(MAGIC_WELCOME, VERSION, 0, *self.sizes, NONCE), peer)
            tx = StateCodec(*self.sizes)
            for k in range(self.states):
                tx.q[:] = k
                self.sock.sendto(tx.pack(0, k, 0, 0, 0, 1000 + k, k * 1e-3, NONCE), peer)
                data = self.sock.recv(256)
                self.commands.append((*COMMAND.unpack_from(data), np.frombuffer(data, "<f8", 2, COMMAND.size)))
        except OSError:
            pass
        finally:
            self.sock.close()


def test_loopback_robot_reads_states_and_answers_with_their_seq():
    plant = ScriptedPlant()
    plant.start()
    robot = LoopbackRobot(("127.0.0.1", plant.port), 2, 2, 2, 1e-3, timeout=0.05, connect_timeout=5.0)
    st = robot.connect()
    assert st.seq == 0 and st.q.tolist() == [0.0, 0.0]
    robot.write(np.array([1.5, -2.5]))
    st = robot.read()
    assert st.seq == 1 and st.q.tolist() == [1.0, 1.0] and st.t == pytest.approx(1e-3)
    robot.write(np.array([0.0, 3.0]))
    robot.read()
    robot.write(np.zeros(2))
    plant.join(5.0)
    with pytest.raises(RobotSilent, match="no state"):  # the plant sent its last state: silence
        robot.read()
    robot.stop()
    seqs = [c[3] for c in plant.commands]
    numbers = [c[4] for c in plant.commands]
    echoes = [c[6] for c in plant.commands]
    assert seqs == [0, 1, 2] and numbers == [1, 2, 3] and echoes == [1000, 1001, 1002]
    assert {c[7] for c in plant.commands} == {NONCE}  # every command carries the session's nonce
    assert plant.commands[0][-1].tolist() == [1.5, -2.5]


def test_loopback_robot_refuses_a_plant_of_other_sizes():
    plant = ScriptedPlant(sizes=(3, 3, 2), states=0)
    plant.start()
    robot = LoopbackRobot(("127.0.0.1", plant.port), 2, 2, 2, 1e-3, connect_timeout=5.0)
    with pytest.raises(ProtocolError, match="nq, nv, m = 3, 3, 2"):
        robot.connect()
    robot.stop()
    plant.join(5.0)


def test_loopback_robot_without_a_plant_is_silent():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    robot = LoopbackRobot(("127.0.0.1", port), 2, 2, 2, 1e-3, connect_timeout=0.3)
    with pytest.raises(RobotSilent, match="no welcome") as err:
        robot.connect()
    robot.stop()
    assert f"`nrftc serve-plant CONFIG --port {port}`" in str(err.value) and "drop --connect" in str(err.value)


# ----------------------------------------------------------------------------------------------- a plant that lies
class LyingProxy(threading.Thread):
    """Between a :class:`LoopbackRobot` and a real plant: forwards both ways, every state through ``lie(bytes) ->
    bytes or None`` (None: not forwarded; the plant's welcome as it is)."""

    def __init__(self, plant_port, lie):
        super().__init__(daemon=True)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.connect(("127.0.0.1", plant_port))
        self.lie, self.client, self.done = lie, None, False

    def run(self):
        while not self.done:
            for s in select.select([self.front, self.back], [], [], 0.05)[0]:
                if s is self.front:
                    data, self.client = self.front.recvfrom(65536)
                    self.back.send(data)
                else:
                    data = self.back.recv(65536)
                    out = self.lie(data) if data[:4] == b"NRFS" else data
                    if self.client is not None and out is not None:
                        self.front.sendto(out, self.client)

    def close(self):
        self.done = True
        self.join(5.0)
        self.front.close()
        self.back.close()


@pytest.fixture(scope="module")
def paper():
    from nrftc.experiment.config import load_experiment

    return load_experiment(Path(__file__).resolve().parents[1] / "configs" / "paper_table2.yaml")


@pytest.fixture
def lying(paper):
    """``lying(lie)``: a real plant (one session, in a thread) behind a :class:`LyingProxy`, which it returns."""
    from nrftc.hw.plant_server import PlantServer

    made = []

    def make(lie):
        server = PlantServer(paper)
        thread = threading.Thread(target=server.serve, args=(1, 5.0), daemon=True)
        thread.start()
        proxy = LyingProxy(server.port, lie)
        proxy.start()
        made.append((server, thread, proxy))
        return proxy

    yield make
    for server, thread, proxy in made:
        proxy.close()
        thread.join(10.0)
        server.close()


def test_oversized_state_datagram_is_refused(lying):
    """Every state 8 bytes longer than the welcome's sizes make it: none is read (it used to be cut to fit and
    read), the robot is silent and says why."""
    proxy = lying(lambda d: d + bytes(8))
    robot = LoopbackRobot(("127.0.0.1", proxy.port), 2, 2, 2, 1e-3, timeout=0.05, connect_timeout=1.0)
    with pytest.raises(RobotSilent, match=r"no state from the plant .*ignored: \d+ of another size"):
        robot.connect()
    assert robot.stats()["states_ignored_size"] > 100
    robot.stop()


def _flip(at, n=1):
    def lie(d):
        d = bytearray(d)
        d[at : at + n] = bytes(b ^ 0xFF for b in d[at : at + n])
        return bytes(d)

    return lie


@pytest.mark.parametrize(
    ("lie", "kind"),
    [(lambda d: d[:-8], "size"), (_flip(0), "header"), (_flip(4), "header"), (_flip(STATE.size - 8), "session")],
    ids=["shorter", "magic", "version", "nonce"],
)
def test_a_state_of_another_size_magic_version_or_session_is_ignored_and_counted(lying, lie, kind):
    robot = LoopbackRobot(("127.0.0.1", lying(lie).port), 2, 2, 2, 1e-3, timeout=0.05, connect_timeout=0.5)
    with pytest.raises(RobotSilent, match="no state from the plant"):
        robot.connect()
    ignored = {k: robot.stats()[f"states_ignored_{k}"] for k in ("size", "header", "session")}
    assert ignored[kind] > 50 and sum(ignored.values()) == ignored[kind]
    robot.stop()


def test_of_the_states_queued_at_a_read_the_one_of_highest_seq_wins(lying):
    """Two valid states queued, the newer first (a reordering network): the read takes the newer, as libfranka
    takes the newest message id."""
    gate = {"open": True}
    proxy = lying(lambda d: d if gate["open"] else None)
    robot = LoopbackRobot(("127.0.0.1", proxy.port), 2, 2, 2, 1e-3, timeout=0.5, connect_timeout=5.0)
    first = robot.connect().seq
    gate["open"] = False  # from now on the test sends the states
    time.sleep(0.01)
    robot._drain(robot._sock)
    state = StateCodec(2, 2, 2)
    for seq in (first + 7, first + 6):
        state.pack(0, seq, 0, 0, 0, 1, seq * 1e-3, robot.nonce)
        proxy.front.sendto(state.buf, proxy.client)
    time.sleep(0.01)
    assert robot.read().seq == first + 7
    robot.stop()
