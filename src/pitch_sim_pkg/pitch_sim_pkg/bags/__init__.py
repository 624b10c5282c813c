"""pitch_sim bags: rosbag2-compatible MCAP recording, repair, validation and offline reading.

No rclpy here (the offline tools and the unit tests run without ROS): the MCAP container is written
by ``mcap``'s writer, message definitions and CDR decoding come from ``rosbags``' type store, so no
MCAP or CDR byte is handled by hand.

A bag is a directory (rosbag2 layout)::

    NAME/
      metadata.yaml      rosbag2 "bagfile information" (version 9): topics, types, counts, custom_data
      NAME_0.mcap        profile "ros2", schemas "ros2msg" (nested definitions concatenated in the
                         ROS 2 format, so any MCAP reader decodes the custom types), channels "cdr"

What a crash costs: messages go into zstd/lz4 chunks of at most ``chunk_size`` bytes and the
writer also closes the open chunk every ``flush_interval_s`` of wall time and hands it to the OS,
so a SIGKILL loses at most the last ``flush_interval_s`` (0.5 s by default) plus one callback.
The file then has no summary and ``metadata.yaml`` is missing; :func:`repair` rewrites a valid
file from every complete record and regenerates ``metadata.yaml``.

The run's parameters (whatever produced the bag) are stored twice: as an MCAP metadata record
named ``pitch_sim`` written before the first chunk (so it survives a crash) and in
``metadata.yaml``'s ``custom_data`` (key ``pitch_sim.params``, JSON).

Modules: ``schema`` (type store, CDR, BagError), ``names`` (bag names, .mcap path), ``writer``
(BagWriter, metadata.yaml), ``inspection`` (inspect, validate, repair), ``readers`` (iter_raw,
read_topics, vehicle_states, ...). The public API is re-exported here, so ``bags.BagWriter``
keeps working. No rclpy in this package, and no import of nodes/.
"""

from pitch_sim_pkg.bags.names import bag_name, mcap_file_of, utc_stamp
from pitch_sim_pkg.bags.readers import (
    Table, find_bags, iter_raw, read_metadata_yaml, read_topics, state_topic, step_gaps,
    vehicle_states)
from pitch_sim_pkg.bags.inspection import BagInfo, RepairReport, inspect, repair, validate
from pitch_sim_pkg.bags.schema import (
    PITCH_PACKAGE, PITCH_TOPICS, BagError, deserialize, msg_file_text, msgdef, offered_qos, qos_dict,
    reliable_qos, ros2msg_schema, serialize, typestore)
from pitch_sim_pkg.contract.topics import STATE_TYPES, normalize_type
from pitch_sim_pkg.bags.writer import (
    BAG_VERSION, COMPRESSIONS, DEFAULT_CHUNK_SIZE, DEFAULT_FLUSH_INTERVAL_S, MCAP_MAGIC,
    META_RECORD, ROSBAG2_RECORD, WRITER_SPECS, BagWriter)

__all__ = [
    "bag_name",
    "BAG_VERSION",
    "BagError",
    "BagInfo",
    "BagWriter",
    "COMPRESSIONS",
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_FLUSH_INTERVAL_S",
    "deserialize",
    "find_bags",
    "inspect",
    "iter_raw",
    "mcap_file_of",
    "MCAP_MAGIC",
    "META_RECORD",
    "msg_file_text",
    "msgdef",
    "normalize_type",
    "offered_qos",
    "qos_dict",
    "PITCH_PACKAGE",
    "PITCH_TOPICS",
    "read_metadata_yaml",
    "read_topics",
    "reliable_qos",
    "ros2msg_schema",
    "repair",
    "RepairReport",
    "ROSBAG2_RECORD",
    "serialize",
    "state_topic",
    "STATE_TYPES",
    "step_gaps",
    "Table",
    "typestore",
    "utc_stamp",
    "WRITER_SPECS",
    "validate",
    "vehicle_states",
]
