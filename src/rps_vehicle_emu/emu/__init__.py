"""rps-emu: the vehicle core wrapped as a MAVLink autopilot (docs/protocol.md).

``mavlink_vehicle`` is the pure sans-I/O core (bytes and ``now_s`` in, frames out);
``process`` is the asyncio shell that moves those bytes over UDP/TCP in real time.
"""
