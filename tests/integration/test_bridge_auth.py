"""Who may reach the stack: Zenoh user/password, mutual TLS, and an access list of puts.

The stack's bridge (``ZenohBridge.for_stack`` with a real ``transport`` section) and peers
with and without the credentials, all real Zenoh sessions on loopback. Certificates are
made for the test with the openssl command line: a CA, certificates it signed, and a
self-signed one it did not.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from bar.cli.main import main
from bar.msgs import Header, JointState, MITCommand
from bar.transport import Bus
from bar.transport.codec import encode
from bar.transport.security import AuthSpec
from bar.transport.spec import TransportSpec
from bar.transport.zenoh_bridge import TransportError, ZenohBridge, topic_key

WAIT_S = 30.0  # a bound on waiting, never an assertion about speed
NS = "r1"
COMMAND = "/remote_policy_controller/command"


@dataclass
class Answer:
    success: bool
    message: str


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for(condition: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


def command(stamp: float) -> MITCommand:
    z = np.zeros(1)
    return MITCommand(Header(stamp), ["a"], z, z, z, z, z)


class Stack:
    """The stack's side: a bus with a damp service, its bridge, the commands that got in."""

    def __init__(self, spec: TransportSpec) -> None:
        self.bus = Bus()
        self.bus.advertise("/bar/mode/damp", lambda _: Answer(True, "damp: done"))
        self.commands: list[float] = []
        self.bus.subscribe(COMMAND, lambda m: self.commands.append(m.header.stamp))
        self.bridge = ZenohBridge.for_stack(self.bus, spec).open()
        self.key = topic_key(spec.key_space(), COMMAND)

    def publish_state(self) -> None:
        self.bus.publisher("/lite/joint_states").publish(
            JointState(Header(0.0), ["a"], np.zeros(1), np.zeros(1), np.zeros(1)))


def peer(endpoint: str, auth: AuthSpec | None, mode: str = "peer") -> ZenohBridge:
    return ZenohBridge(Bus(), connect=[endpoint], key_prefix=f"bar/{NS}", auth=auth,
                       mode=mode, subscribe=["/lite/joint_states"]).open()


def puts_until_received(stack: Stack, sender: ZenohBridge, stamp: float) -> None:
    """Put a command again and again until the stack has it (the link takes a moment)."""

    def arrived() -> bool:
        sender.session.put(stack.key, encode(command(stamp)))
        time.sleep(0.02)
        return stamp in stack.commands

    wait_for(arrived, f"command {stamp}")


def puts(sender: ZenohBridge, stack: Stack, stamp: float, n: int = 20) -> None:
    for _ in range(n):
        sender.session.put(stack.key, encode(command(stamp)))
        time.sleep(0.01)


# ------------------------------------------------------------------- usrpwd + access
@pytest.fixture
def secrets(tmp_path: Path) -> Path:
    (tmp_path / "users.txt").write_text("runner:s3cret\nother:0ther\noperator:0p\n")
    for user, password in (("runner", "s3cret"), ("other", "0ther"), ("operator", "0p"),
                           ("wrong", "guess")):
        (tmp_path / f"{user}.pw").write_text(password + "\n")
    return tmp_path


def creds(secrets: Path, user: str) -> AuthSpec:
    name = "runner" if user == "wrong" else user
    return AuthSpec(user=name, password_file=str(secrets / f"{user}.pw"))


@pytest.fixture
def guarded(secrets: Path) -> Iterator[tuple[Stack, str]]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spec = TransportSpec(
        listen=[endpoint], namespace=NS,
        auth=AuthSpec(users_file=str(secrets / "users.txt")),
        access=[{"user": "runner", "put": [COMMAND]},
                {"user": "operator", "call": ["/bar/mode/damp"]}],
    )
    stack = Stack(spec)
    try:
        yield stack, endpoint
    finally:
        stack.bridge.close()


def test_a_peer_without_the_password_is_refused_one_with_it_gets_in(
    guarded: tuple[Stack, str], secrets: Path,
) -> None:
    stack, endpoint = guarded
    anonymous = peer(endpoint, None)
    wrong = peer(endpoint, creds(secrets, "wrong"))
    runner = peer(endpoint, creds(secrets, "runner"))
    try:
        puts(anonymous, stack, 1.0)
        puts(wrong, stack, 2.0)
        puts_until_received(stack, runner, 3.0)
        assert set(stack.commands) == {3.0}
        assert list(anonymous.session.info.peers_zid()) == []  # never got through the handshake
        assert list(wrong.session.info.peers_zid()) == []
    finally:
        for p in (anonymous, wrong, runner):
            p.close()


def test_the_access_list_says_who_may_put_and_call(guarded: tuple[Stack, str],
                                                   secrets: Path) -> None:
    stack, endpoint = guarded
    other = peer(endpoint, creds(secrets, "other"))
    runner = peer(endpoint, creds(secrets, "runner"))
    operator = peer(endpoint, creds(secrets, "operator"))
    try:
        states = threading.Event()
        other.bus.subscribe("/lite/joint_states", lambda _: states.set())
        # other got in (it may watch the robot) but may not command it
        wait_for(lambda: (stack.publish_state(), states.is_set())[1], "other sees the state")
        puts(other, stack, 1.0)
        puts(operator, stack, 2.0)
        puts_until_received(stack, runner, 3.0)
        assert set(stack.commands) == {3.0}
        # only the operator may call the damp service
        reply = operator.call("/bar/mode/damp", WAIT_S)
        assert reply is not None and reply.success and reply.message == "damp: done"
        assert runner.call("/bar/mode/damp", 1.0) is None
        assert other.call("/bar/mode/damp", 1.0) is None
    finally:
        for p in (other, runner, operator):
            p.close()


def test_bar_mode_presents_the_robot_files_credentials(guarded: tuple[Stack, str],
                                                       secrets: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    _stack, endpoint = guarded
    for user, code in (("operator", 0), ("other", 1)):
        robot = secrets / f"{user}.yaml"
        robot.write_text(f"robot: {{name: {NS}}}\ntransport:\n  auth:\n    user: {user}\n"
                         f"    password_file: {secrets / (user + '.pw')}\n")
        assert main(["mode", "damp", "--config", str(robot), "--connect", endpoint,
                     "--timeout", "2"]) == code
    out, err = capsys.readouterr()
    assert "damp: done" in out
    assert f"robot {NS} at {endpoint} did not answer" in err


# ---------------------------------------------------------------------------- TLS
def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("openssl") is None:
        pytest.skip("the openssl command makes the test certificates")
    d = tmp_path_factory.mktemp("certs")
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    _openssl("req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2",
             "-subj", "/CN=bar test CA", cwd=d)
    (d / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n"
                               "basicConstraints=CA:FALSE\nkeyUsage=digitalSignature\n"
                               "extendedKeyUsage=serverAuth,clientAuth\n")
    for name in ("stack", "runner"):
        _openssl("req", *ec, "-keyout", f"{name}.key", "-out", f"{name}.csr",
                 "-subj", f"/CN={name}", cwd=d)
        _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
                 "-CAcreateserial", "-out", f"{name}.pem", "-days", "2",
                 "-extfile", "ext.cnf", cwd=d)
    _openssl("req", "-x509", *ec, "-keyout", "rogue.key", "-out", "rogue.pem", "-days", "2",
             "-subj", "/CN=runner", "-addext", "subjectAltName=DNS:localhost", cwd=d)
    return d


def tls(certs: Path, name: str) -> AuthSpec:
    return AuthSpec(tls={"ca": str(certs / "ca.pem"), "certificate": str(certs / f"{name}.pem"),
                         "private_key": str(certs / f"{name}.key")})


def test_mutual_tls_admits_a_certificate_of_the_ca_only(certs: Path) -> None:
    endpoint = f"tls/localhost:{free_port()}"
    stack = Stack(TransportSpec(listen=[endpoint], namespace=NS, auth=tls(certs, "stack"),
                                access=[{"cert_common_name": "runner", "put": [COMMAND]}]))
    rogue = peer(endpoint, tls(certs, "rogue"))  # self-signed, though its CN is "runner"
    runner = peer(endpoint, tls(certs, "runner"))
    try:
        puts(rogue, stack, 1.0)
        puts_until_received(stack, runner, 2.0)
        assert set(stack.commands) == {2.0}
        assert list(rogue.session.info.peers_zid()) == []
    finally:
        rogue.close()
        runner.close()
        stack.bridge.close()


def test_a_tls_listener_refuses_a_plain_tcp_peer(certs: Path) -> None:
    port = free_port()
    stack = Stack(TransportSpec(listen=[f"tls/localhost:{port}"], namespace=NS,
                                auth=tls(certs, "stack")))
    plain = peer(f"tcp/127.0.0.1:{port}", None)
    try:
        puts(plain, stack, 1.0)
        assert stack.commands == [] and list(plain.session.info.peers_zid()) == []
    finally:
        plain.close()
        stack.bridge.close()


# ------------------------------------------------------------------ the file's rules
def test_the_transport_section_refuses_auth_that_cannot_work(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="every listen and connect endpoint must be tls/"):
        TransportSpec(auth=tls(tmp_path, "x"))
    with pytest.raises(ValueError, match=r"is a TLS endpoint: auth\.tls names the certificates"):
        TransportSpec(listen=["tls/localhost:7448"])
    with pytest.raises(ValueError, match=r"auth\.users_file must list who may connect"):
        TransportSpec(access=[{"user": "runner", "put": [COMMAND]}])
    with pytest.raises(ValueError, match=r"cert_common_name 'runner': that needs auth\.tls"):
        TransportSpec(auth=AuthSpec(users_file="u"),
                      access=[{"cert_common_name": "runner", "put": [COMMAND]}])
    with pytest.raises(ValueError, match="which the stack does not subscribe to"):
        TransportSpec(auth=AuthSpec(users_file="u"),
                      access=[{"user": "runner", "put": ["/lite/joint_states"]}])
    with pytest.raises(ValueError, match=r"auth\.user and auth\.password_file go together"):
        AuthSpec(user="runner")


def test_a_missing_credentials_file_is_a_clear_error(tmp_path: Path) -> None:
    spec = TransportSpec(listen=[f"tcp/127.0.0.1:{free_port()}"],
                         auth=AuthSpec(users_file=str(tmp_path / "nope.txt")))
    with pytest.raises(TransportError, match=r"auth\.users_file .*nope\.txt is not a readable"):
        ZenohBridge.for_stack(Bus(), spec).open()
    (tmp_path / "empty.pw").write_text("")
    spec = TransportSpec(auth=AuthSpec(user="u", password_file=str(tmp_path / "empty.pw")))
    with pytest.raises(TransportError, match=r"auth\.password_file .*empty\.pw is empty"):
        ZenohBridge(Bus(), connect=["tcp/127.0.0.1:1"], auth=spec.auth).open()
