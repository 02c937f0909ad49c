"""A running system live in Foxglove (``rtcosim foxglove [SYSTEM]``, ``rtcosim run --foxglove``):
the recordings' ``/signals`` channel and schema, served from the RTDB with the foxglove-sdk
WebSocket server; see ``server`` for what is served, the drop policy and the writes.

    with rtdb.attach("vehicle") as db, LiveServer(db, LiveConfig(port=0)) as live:
        print(live.url)
        live.serve()
"""
from io_clients.foxglove.errors import FoxgloveError
from io_clients.foxglove.server import SET_TOPIC, SUBPROTOCOL, LiveConfig, LiveServer, is_loopback

__all__ = ["FoxgloveError", "LiveConfig", "LiveServer", "SET_TOPIC", "SUBPROTOCOL", "is_loopback"]
