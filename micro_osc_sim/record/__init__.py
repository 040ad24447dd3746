"""Recording and replay: rosbag2-compatible MCAP bags, rerun streams, resim, plots.

The node and ``run`` both write through ``BagRecorder.write_message(topic, msg, sim_time_ns)``
(rclpy messages or field dicts) with messages built by ``micro_osc_sim.outputs``;
docs/recording.md
describes the layout, topics, metadata and crash semantics.
"""

from micro_osc_sim.record.reader import Bag, read_bag
from micro_osc_sim.record.recorder import BagRecorder, NullRecorder, recording_metadata

__all__ = ["Bag", "BagRecorder", "NullRecorder", "read_bag", "recording_metadata"]
