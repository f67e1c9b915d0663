"""The nip topics a recorder records by default, and the message types the bag package decodes."""

from __future__ import annotations

__all__ = ["NIP_TOPICS", "STATE_TYPE", "BATCH_TYPE", "OP_TYPE", "STATUS_TYPE", "FORCE_TYPE"]

#: Relative topic names the recorder records by default (what the simulator and the
#: monitor node publish).
NIP_TOPICS = ("state", "contact_force", "operating_point", "state_batch", "vibration_status")
STATE_TYPE = "nip_twin_msgs/msg/NipState"
BATCH_TYPE = "nip_twin_msgs/msg/NipStateBatch"
OP_TYPE = "nip_twin_msgs/msg/OperatingPoint"
STATUS_TYPE = "nip_twin_msgs/msg/VibrationStatus"
FORCE_TYPE = "geometry_msgs/msg/WrenchStamped"
