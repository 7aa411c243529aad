"""rps ground station: prediction across the link delay, SPASM / LQR commands, quickened display.

This package ships alone: it never imports ``rps_vehicle_emu``.
"""
