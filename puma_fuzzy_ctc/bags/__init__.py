"""
Bags: the recorder's rosbag2 format and the reader of recorded runs (no rclpy).

Modules, one concept each:

- `recording`: what the recorder writes besides the messages (`check_output_path`,
  `TopicLoss`, `qos_to_bag`, `DEFAULT_TOPICS`).
- `mcap_scan`: the sequential MCAP scanner (compressed chunks, truncated files).
- `cdr`: decoding of the messages (vectorised JointState and Float64MultiArray decoders,
  `deserialize` for the rest).
- `storage`: which files of a bag to read and with what (MCAP scanner, ``rosbags`` for
  sqlite3 and compressed bags, ``metadata.yaml``).
- `topics`: which topics hold the states (any JointState topic, namespaced ones too), the
  commands, the reference, the diagnostics and the parameter events.
- `runs`: `read_run` and `RunData`, the signals of one recorded run.
- `tf`: ``/tf`` and ``/tf_static`` from the recorded states and the URDF (the recorder's
  `TfWriter`, the TFMessage CDR encoder).
- `export`: a copy of a bag with ``/tf``, ``/tf_static`` and ``robot_description`` added.

Topic names, message types, joint names, the stamp tag and `RECORDER_STATS_KEY` come from
`puma_fuzzy_ctc.wire`; they are re-exported here for the readers of bags.
"""

from puma_fuzzy_ctc.bags.cdr import deserialize
from puma_fuzzy_ctc.bags.recording import (DEFAULT_TOPICS, TopicLoss, check_output_path,
                                           qos_to_bag)
from puma_fuzzy_ctc.bags.runs import RunData, read_run
from puma_fuzzy_ctc.errors import BagError
from puma_fuzzy_ctc.wire import (DEFAULT_JOINTS, RECORDER_STATS_KEY, TOPIC_TYPES,
                                 TRANSIENT_LOCAL_TOPICS)

__all__ = ['RunData', 'read_run', 'BagError', 'DEFAULT_JOINTS', 'DEFAULT_TOPICS',
           'TOPIC_TYPES', 'TRANSIENT_LOCAL_TOPICS', 'RECORDER_STATS_KEY',
           'check_output_path', 'TopicLoss', 'qos_to_bag', 'deserialize']
