"""Small hostile WebSocket servers on the loopback, each in a thread, for the ``ros`` drivers'
edge tests (issue 36): a port that closes at once, a garbage handshake, a WebSocket that sends
binary garbage or malformed JSON, and one that never answers.

Usage: ``with HostileServer("binary") as server: ... server.url ...``.
"""

from __future__ import annotations

import base64
import hashlib
import socket
import threading

KINDS = ("closed", "garbage_handshake", "binary", "malformed_json", "silent")
_GUID = b"258EAFA5-E914-47DA-95CA-C5AB0DC85B11"


def _frame(payload: bytes, opcode: int) -> bytes:
    """One unmasked server frame (FIN set)."""
    head = bytes([0x80 | opcode])
    if len(payload) < 126:
        return head + bytes([len(payload)]) + payload
    return head + bytes([126]) + len(payload).to_bytes(2, "big") + payload


class HostileServer:
    """A server of one ``kind`` (see :data:`KINDS`) on ``127.0.0.1``, port chosen by the system."""

    def __init__(self, kind: str) -> None:
        assert kind in KINDS, kind
        self.kind = kind
        self._socket = socket.create_server(("127.0.0.1", 0))
        self._socket.settimeout(0.2)
        self.port = self._socket.getsockname()[1]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True, name=f"hostile-{kind}")
        self._held: list[socket.socket] = []

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def __enter__(self) -> HostileServer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)
        for held in self._held:
            held.close()
        self._socket.close()

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                client, _ = self._socket.accept()
            except (TimeoutError, OSError):
                continue
            threading.Thread(target=self._client, args=(client,), daemon=True).start()

    def _client(self, client: socket.socket) -> None:
        try:
            if self.kind == "closed":
                client.close()
                return
            request = b""
            client.settimeout(5)
            while b"\r\n\r\n" not in request:
                chunk = client.recv(4096)
                if not chunk:
                    return
                request += chunk
            if self.kind == "garbage_handshake":
                client.sendall(b"\x00\xffHTTP/9 garbage\r\n\x01\x02\r\n\r\n")
                client.close()
                return
            if self.kind == "silent":
                self._held.append(client)  # holds the connection, never answers
                return
            key = next(
                line.split(b":", 1)[1].strip()
                for line in request.split(b"\r\n")
                if line.lower().startswith(b"sec-websocket-key")
            )
            accept = base64.b64encode(hashlib.sha1(key + _GUID).digest())
            client.sendall(
                b"HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\n"
                b"Connection: Upgrade\r\nSec-WebSocket-Accept: " + accept + b"\r\n\r\n"
            )
            payload, opcode = (
                (b"\x8b\x00\xfe garbage \x13", 0x2)
                if self.kind == "binary"
                else (b'{"op": "publish", "topic": ', 0x1)
            )
            client.settimeout(0.05)
            while not self._stop.is_set():
                client.sendall(_frame(payload, opcode))
                try:
                    if client.recv(65536) == b"":
                        break
                except TimeoutError:
                    pass
        except OSError:
            pass
        finally:
            if self.kind != "silent":
                client.close()
