"""MAVLink mapping, pure: what rps puts in and reads out of standard common-dialect messages.

Every module that packs or parses MAVLink imports ``pymavlink.dialects.v20.common``: MAVLink 2
by construction, with nothing to set first (pymavlink's ``mavutil``, which reads ``MAVLINK20``
from the environment, is used only to read tlogs: ``rps_gcs.ident.tlog.mavutil_v2``)."""
