"""`liftnav record --live PORT`: Foxglove's WebSocket server listens while the file is written."""

import socket

from liftnav.bus import ZenohSettings, open_session
from liftnav_tools.record import Recorder
from liftnav_tools.stack import free_tcp_ports


def test_live_recording_serves_foxglove_on_its_port(tmp_path):
    port = free_tcp_ports(1)[0]
    session = open_session(ZenohSettings())
    try:
        recorder = Recorder(session, "robot1", tmp_path / "live.mcap", live_port=port)
        with socket.create_connection(("127.0.0.1", port), timeout=2) as connection:
            request = (f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                       "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
                       "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n")  # fmt: skip
            connection.sendall(request.encode())
            reply = connection.recv(4096).decode(errors="replace")
        assert reply.startswith("HTTP/1.1 101"), reply  # the WebSocket handshake of Foxglove's protocol
        assert recorder.close() == {"frames": 0, "maps": 0, "object_updates": 0, "trajectories": 0}
        assert (tmp_path / "live.mcap").stat().st_size > 0
    finally:
        session.close()
