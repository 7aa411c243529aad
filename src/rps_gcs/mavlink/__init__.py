"""MAVLink mapping, pure: what rps puts in and reads out of standard common-dialect messages."""
