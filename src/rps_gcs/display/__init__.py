"""The quickened display. ``rerun_display`` is the only module in rps that imports rerun."""
