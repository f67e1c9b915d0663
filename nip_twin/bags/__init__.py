"""Recordings (rosbag2 + MCAP): writing, bounded reading, CDR decoding, recovery, loading.

No rclpy here: the ``recorder`` and ``replay`` nodes are thin adapters over this package, and
``nip-twin bag info|recover`` and the offline replay against the twin
(:mod:`nip_twin.replay`, ``nip-twin replay``) run anywhere numpy/rosbags/mcap do.

Modules (docs/bags.md):

* :mod:`.writer`: :class:`BagWriter`, a rosbag2 bag (v9, MCAP) written by rosbags' Writer,
  flushable (bounded loss on SIGKILL), optionally split;
* :mod:`.reader`: :class:`BagReader`, record-by-record reading with hard size bounds
  (truncated and unfinished files yield what they hold);
* :mod:`.schema`: message definitions (:func:`msgdef_for`) and CDR decoding by the schemas
  stored in the bag (:class:`Decoder`);
* :mod:`.recovery`: :func:`recover`, an unfinished recording rewritten as a complete bag;
* :mod:`.recording`: :func:`load_recording`, the nip signals as arrays (:class:`Recording`);
* :mod:`.selection`: :func:`~.selection.load_selection`, a plant recording's signals chosen
  by topic and field (any type, stated units), every bad selection a named error;
* :mod:`.fields`: a topic's numeric fields as arrays, their range and nip-band share;
* :mod:`.inspect`: :func:`~.inspect.inspect_recording` (``nip-twin inspect``), a suggested selection;
* :mod:`.topics`: the default nip topics and the message types decoded;
* :mod:`.errors`: :class:`BagError`, naming the file and the problem.
"""

from .errors import BagError
from .reader import (MAX_CHUNK_BYTES, MAX_METADATA_BYTES, MAX_RECORD_BYTES, MCAP_MAGIC, BagReader,
                     ChannelInfo, RawMessage)
from .recording import OperatingPointRecord, Recording, load_recording
from .recovery import recover
from .schema import Decoder, msgdef_for
from .topics import BATCH_TYPE, FORCE_TYPE, NIP_TOPICS, OP_TYPE, STATE_TYPE, STATUS_TYPE
from .writer import BagWriter, qos_from_dict

__all__ = [
    "BagError", "BagWriter", "BagReader", "ChannelInfo", "RawMessage", "Decoder", "Recording",
    "OperatingPointRecord", "msgdef_for", "qos_from_dict", "recover", "load_recording",
    "NIP_TOPICS", "STATE_TYPE", "BATCH_TYPE", "OP_TYPE", "STATUS_TYPE", "FORCE_TYPE",
    "MAX_RECORD_BYTES", "MAX_CHUNK_BYTES", "MAX_METADATA_BYTES", "MCAP_MAGIC",
]
